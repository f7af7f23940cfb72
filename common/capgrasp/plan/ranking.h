// How the pipeline orders the grasps it carried over from a scan's nearest models.
//
// Each candidate has its stored cross-test counts (how often it closed on its own model's
// nearest neighbours), the inlier share of its neighbour's alignment to the scan, and the mean
// epsilon of its closed results. Three rankings:
// - kCrossTest: the closed count, ties by mean epsilon (the paper's).
// - kCrossTestFit (the default): the cross-test share (closed + 1) / (tested + 2) times the
//   inlier share.
// - kHedged: cross-test x fit, hedged across neighbour models. A candidate's chance
//   to work is taken as the chance that its neighbour is the right shape, aligned right (at
//   first its inlier share), times its cross-test share. All grasps of one neighbour fail
//   together when that neighbour is wrong, so a grasp is only needed after the ones before it
//   failed: after each grasp taken, its model's chance is updated by Bayes' rule as if it had
//   failed, p' = p (1 - s) / (p (1 - s) + 1 - p), and the next grasp is the one with the
//   highest chance. A well-fitting neighbour (p near 1) keeps its grasps on top; a poor fit
//   gives way to the next model after one grasp. The two scales of a model share the update
//   (as a ratio on each one's own inlier share). This ranks for "a success within the first n",
//   the grasp experiment's measure; measured under the structured-light sensor it lost to
//   kCrossTestFit on YCB and tied on psb-subset (docs/results/grasping.md).
// Thread-safe: pure functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

namespace capgrasp::plan {

enum class Ranking { kCrossTestFit = 0, kCrossTest = 1, kHedged = 2 };
std::string_view RankingName(Ranking ranking);  // "crosstest_fit", "crosstest", "hedged"

// What a grasp is ranked by: its cross-test counts, its neighbour's inlier share (the alignment
// to the scan), the mean epsilon of its closed results including its own.
struct RankKey {
  int closed = 0, tested = 0;
  double inlier_share = 0, mean_epsilon = 0;
};
// The smoothed cross-test share (closed + 1) / (tested + 2): no grasp scores 0 or 1.
double CrossTestShare(const RankKey& key);
// Whether `a` ranks before `b` (a strict weak order: for std::stable_sort). kHedged compares as
// kCrossTestFit: the hedge is an order over a whole list (HedgedOrder), not a comparison.
bool RanksBefore(Ranking ranking, const RankKey& a, const RankKey& b);

// A candidate for HedgedOrder: its key and the neighbour model it came from.
struct HedgeItem {
  RankKey key;
  std::int64_t source_model = 0;
};

// The first `count` items in kHedged order (indices into `items`); items with equal chances
// keep the kCrossTestFit order, then their order in `items`. keep(i) false: item i is not taken
// (the scan check dropped it) and updates nothing. keep is called once per item reached, in the
// order taken; an empty keep takes every item.
std::vector<std::size_t> HedgedOrder(std::span<const HedgeItem> items,
                                     std::size_t count,
                                     const std::function<bool(std::size_t)>& keep = {});

}  // namespace capgrasp::plan
