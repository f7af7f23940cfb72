// The psbTable / psbPlot measures against hand-computed values on a 7-item collection.
#include "capgrasp/eval/retrieval_measures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "capgrasp/util/error.h"

namespace capgrasp::eval {
namespace {

constexpr double kTol = 1e-12;

// Classes A = {0, 1, 2}, B = {3, 4, 5}, C = {6} (too small to be a query, but retrievable).
Labels SevenItems() {
  const std::vector<std::string> names = {"A", "A", "A", "B", "B", "B", "C"};
  return MakeLabels(names);
}

// A symmetric matrix with one tie that the item index must break (row 3: items 2 and 5 at 0.3;
// row 5: items 3 and 4 at 0.3).
std::vector<double> SevenMatrix() {
  const int n = 7;
  std::vector<double> d(n * n, 0.0);
  auto set = [&](int i, int j, double v) { d[i * n + j] = d[j * n + i] = v; };
  set(0, 1, 0.2), set(0, 2, 0.5), set(0, 3, 0.1), set(0, 4, 0.6), set(0, 5, 0.7), set(0, 6, 0.3);
  set(1, 2, 0.4), set(1, 3, 0.8), set(1, 4, 0.9), set(1, 5, 0.35), set(1, 6, 0.45);
  set(2, 3, 0.3), set(2, 4, 0.25), set(2, 5, 0.65), set(2, 6, 0.15);
  set(3, 4, 0.05), set(3, 5, 0.3), set(3, 6, 0.75);
  set(4, 5, 0.3), set(4, 6, 0.85);
  set(5, 6, 0.95);
  return d;
}

const QueryResult& QueryOf(const RetrievalResult& r, int item) {
  for (const QueryResult& q : r.queries)
    if (q.item == item) return q;
  throw std::runtime_error("no query for item " + std::to_string(item));
}

TEST(RetrievalMeasures, LabelsNumberClassesByFirstAppearance) {
  const Labels labels = SevenItems();
  ASSERT_EQ(labels.class_names, (std::vector<std::string>{"A", "B", "C"}));
  EXPECT_EQ(labels.item_class, (std::vector<int>{0, 0, 0, 1, 1, 1, 2}));
  EXPECT_EQ(labels.ClassSize(1), 3);
  EXPECT_EQ(labels.ClassSize(2), 1);
}

TEST(RetrievalMeasures, HandComputedQueries) {
  const RetrievalResult r = EvaluateMatrix(SevenItems(), SevenMatrix());
  ASSERT_EQ(r.queries.size(), 6u);  // item 6's class has one member: skipped
  EXPECT_EQ(r.skipped_queries, 1);

  // Query 0 (A): list 3(B) 1(A) 6(C) 2(A) 4(B) 5(B) -> relevance 0 1 0 1 0 0, R = 2.
  const QueryResult& q0 = QueryOf(r, 0);
  EXPECT_EQ(q0.ranked_items, (std::vector<int>{3, 1, 6, 2, 4, 5}));
  EXPECT_EQ(q0.relevant, 2);
  EXPECT_NEAR(q0.scores.nn, 0.0, kTol);
  EXPECT_NEAR(q0.scores.first_tier, 0.5, kTol);         // 1 hit in the top 2
  EXPECT_NEAR(q0.scores.second_tier, 1.0, kTol);        // 2 hits in the top 4
  EXPECT_NEAR(q0.scores.e_measure, 0.5, kTol);          // P = 2/6, R = 1: 2 / (3 + 1)
  EXPECT_NEAR(q0.scores.dcg, (1.0 + 0.5) / 2.0, kTol);  // 1/log2(2) + 1/log2(4) over 1 + 1

  // Query 3 (B): tie 2 vs 5 at 0.3 goes to item 2: list 4 0 2 5 6 1 -> 1 0 0 1 0 0.
  const QueryResult& q3 = QueryOf(r, 3);
  EXPECT_EQ(q3.ranked_items, (std::vector<int>{4, 0, 2, 5, 6, 1}));
  EXPECT_NEAR(q3.scores.nn, 1.0, kTol);
  EXPECT_NEAR(q3.scores.first_tier, 0.5, kTol);
  EXPECT_NEAR(q3.scores.second_tier, 1.0, kTol);
  EXPECT_NEAR(q3.scores.dcg, 0.75, kTol);
  EXPECT_NEAR(q3.scores.precision_at_recall[0], 1.0, kTol);   // p_1 = 1/1
  EXPECT_NEAR(q3.scores.precision_at_recall[19], 0.5, kTol);  // p_2 = 2/4
  // Recall 0.75: x = 0.75 * 2 - 1 = 0.5 -> halfway between p_1 and p_2.
  EXPECT_NEAR(q3.scores.precision_at_recall[14], 0.75, kTol);

  // Query 2 (A): list 6 4 3 1 0 5 -> 0 0 0 1 1 0.
  const QueryResult& q2 = QueryOf(r, 2);
  EXPECT_NEAR(q2.scores.nn, 0.0, kTol);
  EXPECT_NEAR(q2.scores.first_tier, 0.0, kTol);
  EXPECT_NEAR(q2.scores.second_tier, 0.5, kTol);
  EXPECT_NEAR(q2.scores.e_measure, 0.5, kTol);
  EXPECT_NEAR(q2.scores.dcg, (1.0 / std::log2(4.0) + 1.0 / std::log2(5.0)) / 2.0, kTol);
  EXPECT_NEAR(q2.scores.precision_at_recall[19], 2.0 / 5.0, kTol);

  // Query 5 (B): tie 3 vs 4 at 0.3 -> both relevant first: perfect.
  const QueryResult& q5 = QueryOf(r, 5);
  EXPECT_EQ(q5.ranked_items.front(), 3);
  EXPECT_NEAR(q5.scores.first_tier, 1.0, kTol);
  EXPECT_NEAR(q5.scores.dcg, 1.0, kTol);
}

TEST(RetrievalMeasures, HandComputedAverages) {
  const RetrievalResult r = EvaluateMatrix(SevenItems(), SevenMatrix());
  // Per query (0, 1, 2, 3, 4, 5): NN 0 1 0 1 1 1; FT .5 .5 0 .5 .5 1; ST 1 1 .5 1 1 1; E all .5.
  EXPECT_NEAR(r.micro.nn, 4.0 / 6.0, kTol);
  EXPECT_NEAR(r.micro.first_tier, 3.0 / 6.0, kTol);
  EXPECT_NEAR(r.micro.second_tier, 5.5 / 6.0, kTol);
  EXPECT_NEAR(r.micro.e_measure, 0.5, kTol);
  const double d1 = (1.0 + 1.0 / std::log2(3.0)) / 2.0;  // relevance 1 0 1 (queries 1 and 4)
  const double d2 = (0.5 + 1.0 / std::log2(5.0)) / 2.0;
  EXPECT_NEAR(r.micro.dcg, (0.75 + d1 + d2 + 0.75 + d1 + 1.0) / 6.0, kTol);
  // Precision at the hits: q0 1/2, 2/4; q1 1, 2/3; q2 1/4, 2/5; q3 1, 2/4; q4 1, 2/3; q5 1, 1.
  // With R = 2 no query reaches recall levels below 0.5: those levels hold the mean p_1.
  const double mean_p1 = (0.5 + 1 + 0.25 + 1 + 1 + 1) / 6.0;
  const double mean_p2 = (0.5 + 2.0 / 3 + 0.4 + 0.5 + 2.0 / 3 + 1) / 6.0;
  EXPECT_NEAR(r.micro.precision_at_recall[0], mean_p1, kTol);
  EXPECT_NEAR(r.micro.precision_at_recall[9], mean_p1, kTol);  // recall 0.5: x = 0
  EXPECT_NEAR(r.micro.precision_at_recall[14], (mean_p1 + mean_p2) / 2, kTol);
  EXPECT_NEAR(r.micro.precision_at_recall[19], mean_p2, kTol);
  // Macro: class A NN 1/3, class B NN 1.
  ASSERT_EQ(r.classes.size(), 2u);
  EXPECT_EQ(r.classes[0].name, "A");
  EXPECT_NEAR(r.classes[0].scores.nn, 1.0 / 3.0, kTol);
  EXPECT_NEAR(r.classes[1].scores.nn, 1.0, kTol);
  EXPECT_NEAR(r.macro.nn, 2.0 / 3.0, kTol);
  EXPECT_NEAR(r.macro.first_tier, (1.0 / 3.0 + 2.0 / 3.0) / 2.0, kTol);
}

TEST(RetrievalMeasures, RecallAtKCountsQueriesWithTheirClassInTheTopK) {
  const Labels labels = SevenItems();
  const RetrievalResult r = EvaluateMatrix(labels, SevenMatrix());
  // First hit of each query (0..5) at rank 2, 1, 4, 1, 1, 1 (query 2: 6 4 3 1 ...).
  EXPECT_NEAR(RecallAtK(labels, r, 1), 4.0 / 6.0, kTol);  // = NN
  EXPECT_NEAR(RecallAtK(labels, r, 1), r.micro.nn, kTol);
  EXPECT_NEAR(RecallAtK(labels, r, 2), 5.0 / 6.0, kTol);
  EXPECT_NEAR(RecallAtK(labels, r, 3), 5.0 / 6.0, kTol);
  EXPECT_NEAR(RecallAtK(labels, r, 4), 1.0, kTol);
  EXPECT_NEAR(RecallAtK(labels, r, 40), 1.0, kTol);  // longer than the lists
  EXPECT_THROW(RecallAtK(labels, r, 0), Error);
}

TEST(RetrievalMeasures, KeptOwnModelIsARelevantResult) {
  const RetrievalResult r =
      EvaluateMatrix(SevenItems(), SevenMatrix(), {.leave_own_model_out = false});
  // Query 0 now sees itself at distance 0: 0(A) 3(B) 1(A) 6(C) 2(A) 4 5 -> 1 0 1 0 1 0 0, R = 3.
  const QueryResult& q0 = QueryOf(r, 0);
  EXPECT_EQ(q0.relevant, 3);
  EXPECT_EQ(q0.ranked_items.front(), 0);
  EXPECT_NEAR(q0.scores.nn, 1.0, kTol);
  EXPECT_NEAR(q0.scores.first_tier, 2.0 / 3.0, kTol);
  EXPECT_NEAR(q0.scores.second_tier, 1.0, kTol);
  EXPECT_NEAR(q0.scores.e_measure, 2.0 / (7.0 / 3.0 + 1.0), kTol);  // P = 3/7, R = 1
  EXPECT_NEAR(q0.scores.dcg,
              (1 + 1 / std::log2(3.0) + 1 / std::log2(5.0)) / (1 + 1 + 1 / std::log2(3.0)),
              kTol);
  // Hits 1/1, 2/3, 3/5. Recall 0.5: x = 0.5 -> (1 + 2/3) / 2.
  EXPECT_NEAR(q0.scores.precision_at_recall[9], (1 + 2.0 / 3) / 2, kTol);
  EXPECT_NEAR(q0.scores.precision_at_recall[19], 3.0 / 5, kTol);
}

TEST(RetrievalMeasures, InterpolationBetweenHitsAsPsbPlot) {
  // Relevance 1 0 1 0 0 1, R = 3: p = 1, 2/3, 1/2. Recall r -> x = 3r - 1.
  const Scores s = ScoreRankedList({true, false, true, false, false, true}, 3);
  EXPECT_NEAR(s.precision_at_recall[5], 1.0, kTol);                         // r 0.30: x < 0
  EXPECT_NEAR(s.precision_at_recall[6], 0.95 * 1 + 0.05 * 2.0 / 3, kTol);   // r 0.35: x = 0.05
  EXPECT_NEAR(s.precision_at_recall[9], (1 + 2.0 / 3) / 2, kTol);           // r 0.50: x = 0.5
  EXPECT_NEAR(s.precision_at_recall[13], 0.9 * 2.0 / 3 + 0.1 * 0.5, kTol);  // r 0.70: x = 1.1
  EXPECT_NEAR(s.precision_at_recall[19], 0.5, kTol);
}

TEST(RetrievalMeasures, PerfectAndReversedRankings) {
  const Labels labels = SevenItems();
  const int n = 7;
  std::vector<double> perfect(n * n), reversed(n * n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const bool same = labels.item_class[i] == labels.item_class[j];
      perfect[i * n + j] = same ? 0.1 : 0.9;
      reversed[i * n + j] = same ? 0.9 : 0.1;
    }
  }
  const RetrievalResult p = EvaluateMatrix(labels, perfect);
  EXPECT_NEAR(p.micro.nn, 1.0, kTol);
  EXPECT_NEAR(p.micro.first_tier, 1.0, kTol);
  EXPECT_NEAR(p.micro.second_tier, 1.0, kTol);
  EXPECT_NEAR(p.micro.dcg, 1.0, kTol);
  EXPECT_NEAR(p.micro.e_measure, 2.0 / (3.0 + 1.0), kTol);  // top 6 = whole list: P = 2/6
  for (double v : p.micro.precision_at_recall) EXPECT_NEAR(v, 1.0, kTol);

  // Reversed: the 4 other-class items first, then the 2 relevant: hits at ranks 5 and 6.
  const RetrievalResult r = EvaluateMatrix(labels, reversed);
  EXPECT_NEAR(r.micro.nn, 0.0, kTol);
  EXPECT_NEAR(r.micro.first_tier, 0.0, kTol);
  EXPECT_NEAR(r.micro.second_tier, 0.0, kTol);
  EXPECT_NEAR(r.micro.dcg, (1 / std::log2(5.0) + 1 / std::log2(6.0)) / 2.0, kTol);
  EXPECT_NEAR(r.micro.precision_at_recall[0], 1.0 / 5, kTol);
  EXPECT_NEAR(r.micro.precision_at_recall[19], 2.0 / 6, kTol);
  EXPECT_NEAR(r.macro.nn, 0.0, kTol);
}

TEST(RetrievalMeasures, RankingsMatchTheMatrix) {
  const Labels labels = SevenItems();
  const std::vector<double> d = SevenMatrix();
  std::vector<QueryRanking> rankings;
  for (int q = 0; q < 7; ++q) {
    QueryRanking qr{.query_item = q, .results = {}};
    for (int j = 6; j >= 0; --j) qr.results.push_back({j, d[q * 7 + j]});  // own item included
    rankings.push_back(qr);
  }
  const RetrievalResult a = EvaluateMatrix(labels, d);
  const RetrievalResult b = EvaluateRankings(labels, rankings);  // own item dropped
  EXPECT_NEAR(a.micro.nn, b.micro.nn, kTol);
  EXPECT_NEAR(a.micro.dcg, b.micro.dcg, kTol);
  for (int j = 0; j < kRecallLevels; ++j)
    EXPECT_NEAR(a.micro.precision_at_recall[j], b.micro.precision_at_recall[j], kTol);
  ASSERT_EQ(b.queries.size(), 6u);
  EXPECT_EQ(b.queries[0].ranked_items, (std::vector<int>{3, 1, 6, 2, 4, 5}));
}

TEST(RetrievalMeasures, RejectsBadInput) {
  const Labels labels = SevenItems();
  EXPECT_THROW(EvaluateMatrix(labels, std::vector<double>(48, 0.0)), Error);
  std::vector<double> d = SevenMatrix();
  d[8] = std::nan("");
  EXPECT_THROW(EvaluateMatrix(labels, d), Error);
  // A list missing a relevant item, and one listing an item twice.
  QueryRanking missing{.query_item = 0, .results = {{1, 0.1}, {3, 0.2}}};
  EXPECT_THROW(EvaluateRankings(labels, std::vector<QueryRanking>{missing}), Error);
  QueryRanking twice{.query_item = 0, .results = {{1, 0.1}, {2, 0.2}, {2, 0.3}}};
  EXPECT_THROW(EvaluateRankings(labels, std::vector<QueryRanking>{twice}), Error);
  EXPECT_THROW(EvaluateMatrix(labels, SevenMatrix(), {.min_class_size = 0}), Error);
}

}  // namespace
}  // namespace capgrasp::eval
