// LandmarkBook (backend/landmark_book.h): tracks to landmarks, views, and what leaves the book.
#include <gtest/gtest.h>

#include <set>

#include "hvio/backend/landmark_book.h"

using hvio::backend::LandmarkBook;

TEST(LandmarkBook, TracksGetNewLandmarksAndForgetThem) {
  LandmarkBook book;
  EXPECT_FALSE(book.landmarkOf(7).has_value());
  const auto a = book.addLandmark(7, 2);
  const auto b = book.addLandmark(9, 1);
  EXPECT_NE(a, b);
  EXPECT_EQ(book.landmarkOf(7), a);
  book.addView(a);
  EXPECT_EQ(book.views(a), 3);
  book.forgetTrack(7);
  EXPECT_FALSE(book.landmarkOf(7).has_value());
  // The track re-enters with a new index: a key is never reused within a run, even after clear().
  const auto c = book.addLandmark(7, 1);
  EXPECT_NE(c, a);
  book.clear();
  EXPECT_TRUE(book.tracks().empty());
  EXPECT_GT(book.addLandmark(7, 1), c);
}

TEST(LandmarkBook, PruningDropsWhatLeftTheWindow) {
  LandmarkBook book;
  book.pending(1).push_back({3, {10, 10}, 1.f});  // last view in keyframe 3: left the window
  book.pending(2).push_back({5, {20, 20}, 1.f});  // keyframe 5: still in it
  book.pending(3).push_back({8, {30, 30}, 1.f});  // the current keyframe
  book.prunePending(8, [](int kf) { return kf >= 5 && kf < 8; });
  EXPECT_TRUE(book.pending(1).empty());  // recreated empty: it was dropped
  EXPECT_EQ(book.pending(2).size(), 1u);
  EXPECT_EQ(book.pending(3).size(), 1u);
  const auto a = book.addLandmark(11, 1), b = book.addLandmark(12, 1);
  book.pruneMarginalised([&](std::uint64_t id) { return id == b; });
  EXPECT_FALSE(book.landmarkOf(11).has_value());
  EXPECT_EQ(book.landmarkOf(12), b);
  EXPECT_EQ(book.views(a), 0);
  EXPECT_EQ(book.tracks().size(), 1u);
}
