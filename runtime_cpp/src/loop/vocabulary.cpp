#include "hvio/loop/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "hvio/core/errors.h"
#include "hvio/core/features.h"

namespace hvio::loop {

namespace {

// File layout (little-endian, both of the project's targets): kMagic; uint32 branching, levels,
// nodes, words, training images; per node int32 first_child, n_children, word and 32 centre
// bytes; per word float32 idf.
constexpr char kMagic[8] = {'H', 'V', 'I', 'O', 'B', 'O', 'W', '1'};
constexpr size_t kHeaderBytes = sizeof(kMagic) + 5 * sizeof(std::uint32_t);
constexpr size_t kNodeBytes = 3 * sizeof(std::int32_t) + 32;
constexpr int kMaxBranching = 64, kMaxLevels = 8;

using Centre = std::array<std::uint8_t, 32>;

Centre toCentre(const std::uint8_t* d) {
  Centre c;
  std::memcpy(c.data(), d, 32);
  return c;
}

// k-means++ seeding with Hamming distances (deterministic for a given generator state).
std::vector<Centre> seedCentres(const std::vector<const std::uint8_t*>& ds, int k, std::mt19937_64& rng) {
  std::vector<Centre> centres{toCentre(ds[std::uniform_int_distribution<size_t>(0, ds.size() - 1)(rng)])};
  std::vector<double> d2(ds.size(), std::numeric_limits<double>::max());
  while (static_cast<int>(centres.size()) < k) {
    double total = 0;
    for (size_t i = 0; i < ds.size(); ++i) {
      const double d = hammingBits(ds[i], centres.back().data());
      d2[i] = std::min(d2[i], d * d);
      total += d2[i];
    }
    if (total <= 0) break;  // fewer distinct descriptors than k
    double r = std::uniform_real_distribution<double>(0, total)(rng);
    size_t pick = 0;
    while (pick + 1 < ds.size() && (r -= d2[pick]) > 0) ++pick;
    centres.push_back(toCentre(ds[pick]));
  }
  return centres;
}

// Each centre becomes the bitwise majority of its members; members are re-assigned until stable.
std::vector<std::vector<const std::uint8_t*>> kMajority(const std::vector<const std::uint8_t*>& ds, int k,
                                                        int iterations, std::mt19937_64& rng,
                                                        std::vector<Centre>* centres_out) {
  std::vector<Centre> centres = seedCentres(ds, k, rng);
  std::vector<int> assign(ds.size(), -1);
  for (int it = 0; it < iterations; ++it) {
    bool changed = false;
    for (size_t i = 0; i < ds.size(); ++i) {
      int best = 0, best_d = std::numeric_limits<int>::max();
      for (size_t c = 0; c < centres.size(); ++c) {
        const int d = hammingBits(ds[i], centres[c].data());
        if (d < best_d) best_d = d, best = static_cast<int>(c);
      }
      changed |= assign[i] != best;
      assign[i] = best;
    }
    if (!changed) break;
    std::vector<std::array<int, 256>> ones(centres.size(), std::array<int, 256>{});
    std::vector<int> count(centres.size(), 0);
    for (size_t i = 0; i < ds.size(); ++i) {
      ++count[assign[i]];
      for (int bit = 0; bit < 256; ++bit) ones[assign[i]][bit] += (ds[i][bit / 8] >> (bit % 8)) & 1;
    }
    for (size_t c = 0; c < centres.size(); ++c) {
      if (count[c] == 0) continue;  // keeps its centre; dropped below if still empty
      centres[c].fill(0);
      for (int bit = 0; bit < 256; ++bit)
        if (2 * ones[c][bit] > count[c]) centres[c][bit / 8] |= static_cast<std::uint8_t>(1u << (bit % 8));
    }
  }
  std::vector<std::vector<const std::uint8_t*>> members(centres.size());
  for (size_t i = 0; i < ds.size(); ++i) members[assign[i]].push_back(ds[i]);
  centres_out->clear();
  std::vector<std::vector<const std::uint8_t*>> kept;
  for (size_t c = 0; c < centres.size(); ++c) {
    if (members[c].empty()) continue;
    centres_out->push_back(centres[c]);
    kept.push_back(std::move(members[c]));
  }
  return kept;
}

template <typename T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <typename T>
T take(const std::string& bytes, size_t* at) {
  T v;
  std::memcpy(&v, bytes.data() + *at, sizeof(T));
  *at += sizeof(T);
  return v;
}

[[noreturn]] void bad(const std::string& path, const std::string& field, const std::string& value,
                      const std::string& why) {
  throw InputError(path + ": vocabulary field '" + field + "' = " + value + ": " + why);
}

}  // namespace

Vocabulary Vocabulary::train(const std::vector<cv::Mat>& descriptors_per_image, const VocabularyParams& p) {
  if (p.branching < 2 || p.branching > kMaxBranching || p.levels < 1 || p.levels > kMaxLevels)
    throw InputError("vocabulary: branching " + std::to_string(p.branching) + " / levels " + std::to_string(p.levels) +
                     " out of range (2.." + std::to_string(kMaxBranching) + " / 1.." + std::to_string(kMaxLevels) +
                     ")");
  std::vector<const std::uint8_t*> all;
  for (size_t i = 0; i < descriptors_per_image.size(); ++i) {
    const cv::Mat& d = descriptors_per_image[i];
    if (d.empty()) continue;
    if (d.type() != CV_8U || d.cols != 32 || !d.isContinuous())
      throw InputError("vocabulary: descriptors of image " + std::to_string(i) + " are not 32-byte ORB rows");
    for (int r = 0; r < d.rows; ++r) all.push_back(d.ptr<std::uint8_t>(r));
  }
  if (all.empty()) throw InputError("vocabulary: the training images gave no descriptors");
  Vocabulary v;
  v.branching_ = p.branching;
  v.levels_ = p.levels;
  v.nodes_.emplace_back();  // the root: no centre of its own
  std::mt19937_64 rng(p.seed);
  // Breadth first, so that each node's children are contiguous.
  struct Open {
    int node, depth;
    std::vector<const std::uint8_t*> members;
  };
  std::vector<Open> open{{0, 0, std::move(all)}};
  for (size_t next = 0; next < open.size(); ++next) {
    Open o = std::move(open[next]);
    const bool leaf = o.depth == p.levels || o.members.size() <= 1;
    if (leaf) {
      v.nodes_[o.node].word = static_cast<int>(v.idf_.size());
      v.idf_.push_back(0.f);
      continue;
    }
    std::vector<Centre> centres;
    auto groups = kMajority(o.members, std::min<int>(p.branching, static_cast<int>(o.members.size())), p.iterations,
                            rng, &centres);
    v.nodes_[o.node].first_child = static_cast<int>(v.nodes_.size());
    v.nodes_[o.node].n_children = static_cast<int>(centres.size());
    for (size_t c = 0; c < centres.size(); ++c) {
      Node child;
      child.centre = centres[c];
      v.nodes_.push_back(child);
      open.push_back({static_cast<int>(v.nodes_.size()) - 1, o.depth + 1, std::move(groups[c])});
    }
  }
  v.weightWords(descriptors_per_image);
  return v;
}

// idf_w = log(N / n_w), n_w the training images holding word w (every word holds at least one).
void Vocabulary::weightWords(const std::vector<cv::Mat>& descriptors_per_image) {
  std::vector<int> holding(idf_.size(), 0);
  int n = 0;
  for (const cv::Mat& d : descriptors_per_image) {
    if (d.empty()) continue;
    ++n;
    std::vector<int> ws;
    for (int r = 0; r < d.rows; ++r) ws.push_back(wordOf(d.ptr<std::uint8_t>(r)));
    std::sort(ws.begin(), ws.end());
    ws.erase(std::unique(ws.begin(), ws.end()), ws.end());
    for (int w : ws) ++holding[w];
  }
  training_images_ = n;
  for (size_t w = 0; w < idf_.size(); ++w)
    idf_[w] = holding[w] > 0 ? static_cast<float>(std::log(static_cast<double>(n) / holding[w])) : 0.f;
}

int Vocabulary::wordOf(const std::uint8_t* d) const {
  int node = 0;
  while (nodes_[node].n_children > 0) {
    int best = nodes_[node].first_child, best_d = std::numeric_limits<int>::max();
    for (int c = nodes_[node].first_child; c < nodes_[node].first_child + nodes_[node].n_children; ++c) {
      const int dist = hammingBits(d, nodes_[c].centre.data());
      if (dist < best_d) best_d = dist, best = c;
    }
    node = best;
  }
  return nodes_[node].word;
}

BowVector Vocabulary::transform(const cv::Mat& descriptors) const {
  BowVector out;
  if (descriptors.empty() || nodes_.empty()) return out;
  if (descriptors.type() != CV_8U || descriptors.cols != 32)
    throw InputError("vocabulary: descriptors to transform are not 32-byte ORB rows");
  std::vector<int> ws;
  for (int r = 0; r < descriptors.rows; ++r) ws.push_back(wordOf(descriptors.ptr<std::uint8_t>(r)));
  std::sort(ws.begin(), ws.end());
  double total = 0;
  for (size_t i = 0; i < ws.size();) {
    size_t j = i;
    while (j < ws.size() && ws[j] == ws[i]) ++j;
    const float weight = static_cast<float>(j - i) * idf_[ws[i]];  // tf x idf; tf's 1/n cancels below
    if (weight > 0) out.emplace_back(ws[i], weight), total += weight;
    i = j;
  }
  for (auto& [w, weight] : out) weight = static_cast<float>(weight / total);
  return out;
}

nlohmann::json Vocabulary::describe() const {
  return {{"branching", branching_},
          {"levels", levels_},
          {"nodes", nodes_.size()},
          {"words", idf_.size()},
          {"training_images", training_images_}};
}

void Vocabulary::save(const std::string& path) const {
  std::string out(kMagic, sizeof(kMagic));
  for (std::uint32_t v : {static_cast<std::uint32_t>(branching_), static_cast<std::uint32_t>(levels_),
                          static_cast<std::uint32_t>(nodes_.size()), static_cast<std::uint32_t>(idf_.size()),
                          static_cast<std::uint32_t>(training_images_)})
    put(out, v);
  for (const Node& n : nodes_) {
    put<std::int32_t>(out, n.first_child);
    put<std::int32_t>(out, n.n_children);
    put<std::int32_t>(out, n.word);
    out.append(reinterpret_cast<const char*>(n.centre.data()), 32);
  }
  for (float w : idf_) put(out, w);
  const std::string tmp = path + ".partial";  // nothing half-written under the final name
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(out.data(), static_cast<std::streamsize>(out.size()));
    if (!f) throw InputError(path + ": cannot write the vocabulary");
  }
  std::filesystem::rename(tmp, path);
}

Vocabulary Vocabulary::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": vocabulary file not found or not readable");
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() < kHeaderBytes || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    bad(path, "magic", "'" + bytes.substr(0, std::min<size_t>(8, bytes.size())) + "'", "not an HVIOBOW1 vocabulary");
  size_t at = sizeof(kMagic);
  Vocabulary v;
  v.branching_ = static_cast<int>(take<std::uint32_t>(bytes, &at));
  v.levels_ = static_cast<int>(take<std::uint32_t>(bytes, &at));
  const std::uint32_t n_nodes = take<std::uint32_t>(bytes, &at), n_words = take<std::uint32_t>(bytes, &at);
  v.training_images_ = static_cast<int>(take<std::uint32_t>(bytes, &at));
  if (v.branching_ < 2 || v.branching_ > kMaxBranching)
    bad(path, "branching", std::to_string(v.branching_), "not in 2..64");
  if (v.levels_ < 1 || v.levels_ > kMaxLevels) bad(path, "levels", std::to_string(v.levels_), "not in 1..8");
  if (n_nodes < 1 || n_words < 1 || n_words > n_nodes)
    bad(path, "nodes", std::to_string(n_nodes) + " (words " + std::to_string(n_words) + ")", "no tree");
  const size_t expected = kHeaderBytes + size_t{n_nodes} * kNodeBytes + size_t{n_words} * sizeof(float);
  if (bytes.size() != expected)
    bad(path, "size", std::to_string(bytes.size()) + " bytes", "expected " + std::to_string(expected));
  std::vector<int> word_seen(n_words, 0);
  v.nodes_.resize(n_nodes);
  for (std::uint32_t i = 0; i < n_nodes; ++i) {
    Node& n = v.nodes_[i];
    n.first_child = take<std::int32_t>(bytes, &at);
    n.n_children = take<std::int32_t>(bytes, &at);
    n.word = take<std::int32_t>(bytes, &at);
    std::memcpy(n.centre.data(), bytes.data() + at, 32);
    at += 32;
    const std::string field = "node " + std::to_string(i);
    const bool leaf = n.n_children == 0;
    // Children come after their parent (breadth first): no cycle can be written.
    if (!leaf && (n.n_children < 0 || n.n_children > v.branching_ || n.first_child <= static_cast<int>(i) ||
                  static_cast<std::int64_t>(n.first_child) + n.n_children > n_nodes))
      bad(path, field + " children", std::to_string(n.first_child) + "+" + std::to_string(n.n_children),
          "out of the tree");
    if (leaf != (n.word >= 0) || n.word >= static_cast<int>(n_words) || (leaf && word_seen[n.word]++))
      bad(path, field + " word", std::to_string(n.word), "a leaf holds exactly one word, each word one leaf");
  }
  v.idf_.resize(n_words);
  for (std::uint32_t w = 0; w < n_words; ++w) {
    v.idf_[w] = take<float>(bytes, &at);
    if (!std::isfinite(v.idf_[w]) || v.idf_[w] < 0)
      bad(path, "idf " + std::to_string(w), std::to_string(v.idf_[w]), "not >= 0");
    if (!word_seen[w]) bad(path, "word " + std::to_string(w), "no leaf", "every word is a leaf");
  }
  return v;
}

double bowScore(const BowVector& a, const BowVector& b) {
  double s = 0;
  for (size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i].first < b[j].first) {
      ++i;
    } else if (b[j].first < a[i].first) {
      ++j;
    } else {
      s += std::min(a[i].second, b[j].second);
      ++i, ++j;
    }
  }
  return s;
}

int BowDatabase::add(const BowVector& v) {
  for (const auto& [w, weight] : v) {
    if (w < 0 || w >= static_cast<int>(inverted_.size()))
      throw InputError("BowDatabase: word " + std::to_string(w) + " out of the vocabulary");
    inverted_[w].emplace_back(size_, weight);
  }
  return size_++;
}

std::vector<double> BowDatabase::scores(const BowVector& query) const {
  std::vector<double> s(static_cast<size_t>(size_), 0.0);
  for (const auto& [w, weight] : query) {
    if (w < 0 || w >= static_cast<int>(inverted_.size())) continue;
    for (const auto& [image, weight_i] : inverted_[w]) s[image] += std::min(weight, weight_i);
  }
  return s;
}

}  // namespace hvio::loop
