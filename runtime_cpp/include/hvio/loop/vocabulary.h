// A bag-of-words vocabulary of ORB descriptors for place recognition (docs/loop_closure.md).
// The published design of DBoW2 (Galvez-Lopez and Tardos, 2012), written here: a tree of
// k-majority clusters `levels` deep (k-means with Hamming distance and a bitwise-majority
// centre), its leaves the words, each weighted by its inverse document frequency over the
// training images; an image is the L1-normalised TF-IDF histogram of its descriptors' words;
// two images score 1 - |a - b|_1 / 2 (1: the same words in the same proportions, 0: none shared).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace hvio::loop {

/// One image's words: (word id, weight), sorted by word id, weights summing to 1.
using BowVector = std::vector<std::pair<int, float>>;

struct VocabularyParams {
  int branching = 10;      ///< k: children per node
  int levels = 4;          ///< depth of the tree: at most k^levels words
  int iterations = 12;     ///< k-majority iterations per node (it stops earlier once stable)
  std::uint64_t seed = 0;  ///< k-means++ seeding: the same seed and data give the same tree
};

class Vocabulary {
 public:
  Vocabulary() = default;
  /// Builds the tree from the descriptors of each training image (CV_8U, 32 bytes a row) and
  /// weights each word by log(images / images holding it). Throws InputError on a bad matrix.
  static Vocabulary train(const std::vector<cv::Mat>& descriptors_per_image, const VocabularyParams& params);
  /// Reads a file written by save(); every field is checked (InputError naming file, field, value).
  static Vocabulary load(const std::string& path);
  /// Binary, little-endian: the layout is written out in vocabulary.cpp (kMagic and writeNode).
  void save(const std::string& path) const;

  /// The image's TF-IDF word histogram, L1-normalised (empty for no descriptors).
  BowVector transform(const cv::Mat& descriptors) const;
  int words() const { return static_cast<int>(idf_.size()); }
  int branching() const { return branching_; }
  int levels() const { return levels_; }
  bool empty() const { return nodes_.empty(); }
  nlohmann::json describe() const;  ///< branching, levels, nodes, words, training images

 private:
  struct Node {
    std::array<std::uint8_t, 32> centre{};
    int first_child = -1;  ///< children are nodes_[first_child, first_child + n_children)
    int n_children = 0;
    int word = -1;  ///< leaves only
  };
  int wordOf(const std::uint8_t* descriptor) const;
  void weightWords(const std::vector<cv::Mat>& descriptors_per_image);

  int branching_ = 0, levels_ = 0, training_images_ = 0;
  std::vector<Node> nodes_;  ///< nodes_[0] is the root
  std::vector<float> idf_;   ///< per word
};

/// 1 - |a - b|_1 / 2 for L1-normalised histograms: the sum over shared words of min(a_w, b_w).
double bowScore(const BowVector& a, const BowVector& b);

/// An inverted file (word -> the images holding it) that scores a query against every image
/// added so far in time proportional to the postings of the query's words.
class BowDatabase {
 public:
  explicit BowDatabase(int words) : inverted_(static_cast<size_t>(words)) {}
  /// Adds an image; returns its index (0, 1, ...).
  int add(const BowVector& v);
  /// bowScore of the query against each added image, by index.
  std::vector<double> scores(const BowVector& query) const;
  int size() const { return size_; }

 private:
  std::vector<std::vector<std::pair<int, float>>> inverted_;  ///< word -> (image, weight)
  int size_ = 0;
};

}  // namespace hvio::loop
