// Python bindings of loop closure's place recognition: training and reading the bag-of-words
// vocabulary (hvio train vocabulary) with the very code the loop thread uses.
#include <opencv2/imgcodecs.hpp>

#include "bindings.h"

#include "hvio/core/errors.h"
#include "hvio/loop/keyframe_features.h"
#include "hvio/loop/vocabulary.h"

namespace hvio::python {

namespace {

// The loop database's ORB of one image file, read grey.
cv::Mat orbOfImage(const std::string& path, int orb_features) {
  const cv::Mat grey = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (grey.empty()) throw InputError(path + ": not an image OpenCV can read");
  return loop::orbDescriptors(grey, orb_features);
}

nlohmann::json trainVocabulary(const std::vector<std::string>& images, const loop::VocabularyParams& params,
                               int orb_features, const std::string& out_path) {
  std::vector<cv::Mat> descriptors;
  for (const std::string& path : images) descriptors.push_back(orbOfImage(path, orb_features));
  const loop::Vocabulary v = loop::Vocabulary::train(descriptors, params);
  v.save(out_path);
  nlohmann::json j = v.describe();
  size_t total = 0;
  for (const cv::Mat& d : descriptors) total += static_cast<size_t>(d.rows);
  j["descriptors"] = total;
  return j;
}

}  // namespace

void bindLoop(py::module_& m) {
  m.def(
      "train_vocabulary",
      [](const std::vector<std::string>& images, int branching, int levels, int iterations, std::uint64_t seed,
         int orb_features, const std::string& out_path) {
        loop::VocabularyParams p{branching, levels, iterations, seed};
        nlohmann::json j;
        {
          py::gil_scoped_release release;  // minutes of C++: let Python threads (progress) run
          j = trainVocabulary(images, p, orb_features, out_path);
        }
        return toPython(j);
      },
      py::arg("images"), py::arg("branching"), py::arg("levels"), py::arg("iterations"), py::arg("seed"),
      py::arg("orb_features"), py::arg("out_path"),
      "ORB (the loop database's) on each image, a k-majority tree over all descriptors, IDF weights; "
      "writes the vocabulary file and returns its description.");
  m.def(
      "describe_vocabulary", [](const std::string& path) { return toPython(loop::Vocabulary::load(path).describe()); },
      py::arg("path"), "Reads and checks a vocabulary file (InputError naming the field); its description.");
  m.def(
      "bow_scores",
      [](const std::string& path, const std::vector<std::string>& images, int orb_features) {
        const loop::Vocabulary v = loop::Vocabulary::load(path);
        std::vector<loop::BowVector> bows;
        for (const std::string& image : images) bows.push_back(v.transform(orbOfImage(image, orb_features)));
        std::vector<std::vector<double>> s(bows.size(), std::vector<double>(bows.size()));
        for (size_t i = 0; i < bows.size(); ++i)
          for (size_t j = 0; j < bows.size(); ++j) s[i][j] = loop::bowScore(bows[i], bows[j]);
        return s;
      },
      py::arg("path"), py::arg("images"), py::arg("orb_features") = 600,
      "The bag-of-words score of every pair of the images under the vocabulary (a square list).");
}

}  // namespace hvio::python
