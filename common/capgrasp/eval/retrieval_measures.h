// Shape-retrieval measures of the Princeton Shape Benchmark (its psbTable and psbPlot tools),
// as defined in shared/reference/retrieval-evaluation.md, for a classified collection and either
// a full dissimilarity matrix or one ranked list per query.
//
// Ranking: each query's list is sorted by (dissimilarity, item index): ties go to the lower
// index. Queries of classes with min_class_size - 1 (default 2) or fewer members are skipped,
// but their items stay in every list as irrelevant results.
//
// The query's own item (`leave_own_model_out`):
//   true  (default, psbTable; and for scan queries, the only honest choice): the query's own
//         item is not in its list. R = C - 1 relevant items are retrievable (C = class size,
//         query included). For a full matrix this is psbTable's exclusion of the diagonal; for
//         scan queries it means the query's model is removed from the database.
//   false (the "kept" variant, psbPlot's USE_QUERY build): the own item stays in the list as a
//         retrievable RELEVANT item at its own dissimilarity (0 on a matrix diagonal, so it is
//         usually the first hit), and R = C. This is how the seed paper's precision-recall plot
//         may have counted; report it only beside the left-out figures.
// Per query, with L = list length and rel_i = 1 when the i-th result (0-based) is relevant:
//   nearest neighbour  rel_0
//   first tier         hits in the top R, / R
//   second tier        hits in the top min(2R, L), / R
//   E-measure          2 / (1/P + 1/Rc) over the top K = min(L, 32): P = hits/K, Rc = hits/R
//                      (0 when there is no hit)
//   DCG                (rel_0 + sum_{i>=1} rel_i / log2(i+1)) over the whole list, divided by
//                      the same sum for R relevant items at the top
//   precision-recall   p_k = k / rank_k at the k-th relevant hit (k = 1..R, rank 1-based), and
//                      at recall level r = j/20 (j = 1..20) psbPlot's linear interpolation
//                      between hits: x = r R - 1, p = p[floor x] (1 - dx) + p[floor x + 1] dx.
//                      psbPlot averages a level only over queries with r R >= 1 (the level is not
//                      below their first hit); so do we. Below the first hit (r R < 1) a query's
//                      own curve holds p_1, and where NO query reaches a level (every class has
//                      fewer than 1/r retrievable items, e.g. recall 0.05 with classes of 10),
//                      the level's average is taken over all queries' p_1 values instead of
//                      psbPlot's 0.
// Averages: micro (over queries) and macro (per class over its queries, then over classes).
// Pure functions of their inputs; thread-safe; deterministic.
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace capgrasp::eval {

inline constexpr int kRecallLevels = 20;  // recall 0.05, 0.10, ..., 1.00

// The class of each item of a collection, items numbered 0..n-1.
struct Labels {
  std::vector<std::string> class_names;  // class index -> name
  std::vector<int> item_class;           // item -> class index in [0, class_names.size())

  int num_items() const { return static_cast<int>(item_class.size()); }
  int ClassSize(int class_index) const;
  // Throws Error(kInvalidInput) for a class index out of range.
  void Validate() const;
};
// Labels from one class name per item; classes are numbered in order of first appearance.
Labels MakeLabels(std::span<const std::string> item_class_names);

struct RetrievalOptions {
  // See the header comment: true removes the query's own item from its list.
  bool leave_own_model_out = true;
  // Queries of classes with fewer members are skipped (psbTable's CUTOFF 2 -> 3). >= 1.
  int min_class_size = 3;
  // Depth of the E-measure (psbTable's K). >= 1.
  int e_measure_depth = 32;

  // Throws Error(kInvalidInput) naming the bad field.
  void Validate() const;
};

// The scores of one query, or their average.
struct Scores {
  double nn = 0;
  double first_tier = 0;
  double second_tier = 0;
  double e_measure = 0;
  double dcg = 0;
  std::array<double, kRecallLevels> precision_at_recall{};
};

struct QueryResult {
  int query = -1;    // caller's query number (EvaluateRankings) or item (EvaluateMatrix)
  int item = -1;     // the query's item (whose class is relevant)
  int relevant = 0;  // R
  Scores scores;
  std::vector<int> ranked_items;  // the sorted list the scores were computed on
};

struct ClassResult {
  int class_index = -1;
  std::string name;
  int size = 0;     // members in the collection
  int queries = 0;  // evaluated queries of this class
  Scores scores;    // mean over its queries
};

struct RetrievalResult {
  std::vector<QueryResult> queries;  // evaluated queries, in input order
  std::vector<ClassResult> classes;  // classes with at least one evaluated query, by index
  Scores micro;                      // over queries
  Scores macro;                      // over classes
  int skipped_queries = 0;           // queries of classes below min_class_size
};

// psbTable / psbPlot on an n x n row-major dissimilarity matrix (row = query, column = item),
// every item a query. Throws Error(kInvalidInput) for a wrong size or a non-finite entry.
RetrievalResult EvaluateMatrix(const Labels& labels,
                               std::span<const double> matrix,
                               const RetrievalOptions& options = {});

// One query: the item whose class is relevant, and its results (any order; sorted here).
struct RankedResult {
  int item = -1;
  double distance = 0;
};
struct QueryRanking {
  int query_item = -1;
  std::vector<RankedResult> results;
};
// The measures over per-query lists (e.g. scan queries, several per item). Each list must hold
// every item of the query's class (the query's own item only when it is kept; it is dropped
// when leave_own_model_out) and no item twice. Throws Error(kInvalidInput) otherwise.
RetrievalResult EvaluateRankings(const Labels& labels,
                                 std::span<const QueryRanking> queries,
                                 const RetrievalOptions& options = {});

// Recall at K: the share of `result`'s evaluated queries whose first k ranked items (the own
// item left out when it was) hold an item of the query's class; k >= 1, a list shorter than k
// counts whole. A diagnostic of a first stage that a re-ranker sees the top K of: a class it
// never gets cannot be put first.
double RecallAtK(const Labels& labels, const RetrievalResult& result, int k);

// The measures of one sorted list of relevance flags with R relevant items in it (exposed for
// tests and for callers with their own lists).
Scores ScoreRankedList(const std::vector<bool>& relevant_flags, int relevant, int e_depth = 32);

}  // namespace capgrasp::eval
