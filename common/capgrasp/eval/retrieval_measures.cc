#include "capgrasp/eval/retrieval_measures.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp::eval {
namespace {

// True when recall level j (1-based, r = j / 20) is not below the first of R hits: r R >= 1.
bool LevelReached(int level, int relevant) { return level * relevant >= kRecallLevels; }

// Averages of several scores; the precision-recall levels with psbPlot's validity rule.
struct Accumulator {
  Scores sum;
  std::array<double, kRecallLevels> pr_valid_sum{};
  std::array<int, kRecallLevels> pr_valid_count{};
  int count = 0;

  void Add(const Scores& s, int relevant) {
    sum.nn += s.nn;
    sum.first_tier += s.first_tier;
    sum.second_tier += s.second_tier;
    sum.e_measure += s.e_measure;
    sum.dcg += s.dcg;
    for (int j = 0; j < kRecallLevels; ++j) {
      sum.precision_at_recall[j] += s.precision_at_recall[j];
      if (LevelReached(j + 1, relevant)) {
        pr_valid_sum[j] += s.precision_at_recall[j];
        ++pr_valid_count[j];
      }
    }
    ++count;
  }

  Scores Mean() const {
    Scores m;
    if (count == 0) return m;
    const double n = count;
    m.nn = sum.nn / n;
    m.first_tier = sum.first_tier / n;
    m.second_tier = sum.second_tier / n;
    m.e_measure = sum.e_measure / n;
    m.dcg = sum.dcg / n;
    for (int j = 0; j < kRecallLevels; ++j) {
      m.precision_at_recall[j] = pr_valid_count[j] > 0 ? pr_valid_sum[j] / pr_valid_count[j]
                                                       : sum.precision_at_recall[j] / n;
    }
    return m;
  }
};

struct Entry {
  int item;
  double distance;
};

// Sorts by (distance, item) and scores the list for a query of `query_class`.
QueryResult ScoreQuery(const Labels& labels,
                       int query_number,
                       int query_item,
                       std::vector<Entry> list,
                       int relevant,
                       const RetrievalOptions& options) {
  std::sort(list.begin(), list.end(), [](const Entry& a, const Entry& b) {
    return a.distance != b.distance ? a.distance < b.distance : a.item < b.item;
  });
  const int query_class = labels.item_class[query_item];
  std::vector<bool> flags(list.size());
  QueryResult q;
  q.query = query_number;
  q.item = query_item;
  q.relevant = relevant;
  q.ranked_items.reserve(list.size());
  for (std::size_t i = 0; i < list.size(); ++i) {
    flags[i] = labels.item_class[list[i].item] == query_class;
    q.ranked_items.push_back(list[i].item);
  }
  q.scores = ScoreRankedList(flags, relevant, options.e_measure_depth);
  return q;
}

RetrievalResult Summarise(const Labels& labels, std::vector<QueryResult> queries, int skipped) {
  RetrievalResult r;
  r.skipped_queries = skipped;
  Accumulator micro;
  std::map<int, Accumulator> per_class;
  std::map<int, int> class_relevant;
  for (const QueryResult& q : queries) {
    micro.Add(q.scores, q.relevant);
    const int c = labels.item_class[q.item];
    per_class[c].Add(q.scores, q.relevant);
    // Every query of a class has the same R (C - 1 or C), so the class curve has it too.
    class_relevant[c] = q.relevant;
  }
  r.micro = micro.Mean();
  Accumulator macro;
  for (const auto& [c, acc] : per_class) {
    ClassResult cr;
    cr.class_index = c;
    cr.name = labels.class_names[c];
    cr.size = labels.ClassSize(c);
    cr.queries = acc.count;
    cr.scores = acc.Mean();
    macro.Add(cr.scores, class_relevant[c]);
    r.classes.push_back(std::move(cr));
  }
  r.macro = macro.Mean();
  r.queries = std::move(queries);
  return r;
}

}  // namespace

int Labels::ClassSize(int class_index) const {
  return static_cast<int>(std::count(item_class.begin(), item_class.end(), class_index));
}

void Labels::Validate() const {
  for (std::size_t i = 0; i < item_class.size(); ++i) {
    if (item_class[i] < 0 || item_class[i] >= static_cast<int>(class_names.size())) {
      ThrowInvalid("labels: item " + std::to_string(i) + " has class index " +
                   std::to_string(item_class[i]) + ", outside [0, " +
                   std::to_string(class_names.size()) + ")");
    }
  }
}

Labels MakeLabels(std::span<const std::string> item_class_names) {
  Labels labels;
  std::map<std::string, int> index;
  for (const std::string& name : item_class_names) {
    auto [it, inserted] = index.emplace(name, static_cast<int>(labels.class_names.size()));
    if (inserted) labels.class_names.push_back(name);
    labels.item_class.push_back(it->second);
  }
  return labels;
}

void RetrievalOptions::Validate() const {
  if (min_class_size < 1)
    ThrowInvalid("RetrievalOptions.min_class_size: " + std::to_string(min_class_size) + " < 1");
  if (e_measure_depth < 1)
    ThrowInvalid("RetrievalOptions.e_measure_depth: " + std::to_string(e_measure_depth) + " < 1");
}

Scores ScoreRankedList(const std::vector<bool>& flags, int relevant, int e_depth) {
  Scores s;
  const int n = static_cast<int>(flags.size());
  CAPGRASP_CHECK(relevant >= 1, "ScoreRankedList: no relevant item");
  CAPGRASP_CHECK(static_cast<int>(std::count(flags.begin(), flags.end(), true)) == relevant,
                 "ScoreRankedList: relevant count does not match the flags");
  s.nn = (n > 0 && flags[0]) ? 1.0 : 0.0;

  const int first = std::min(relevant, n);
  const int second = std::min(2 * relevant, n);
  int hits = 0;
  for (int i = 0; i < first; ++i) hits += flags[i];
  s.first_tier = static_cast<double>(hits) / relevant;
  for (int i = first; i < second; ++i) hits += flags[i];
  s.second_tier = static_cast<double>(hits) / relevant;

  const int k = std::min(n, e_depth);
  int e_hits = 0;
  for (int i = 0; i < k; ++i) e_hits += flags[i];
  if (e_hits > 0) {
    const double p = static_cast<double>(e_hits) / k;
    const double r = static_cast<double>(e_hits) / relevant;
    s.e_measure = 2.0 / (1.0 / p + 1.0 / r);
  }

  double dcg = 0, ideal = 0;
  for (int i = 0; i < n; ++i) {
    const double gain = i == 0 ? 1.0 : 1.0 / std::log2(i + 1.0);
    if (flags[i]) dcg += gain;
    if (i < relevant) ideal += gain;
  }
  s.dcg = dcg / ideal;

  // Precision at each relevant hit, then psbPlot's interpolation at r = j / 20.
  std::vector<double> p;
  p.reserve(relevant);
  for (int i = 0, found = 0; i < n; ++i) {
    if (flags[i]) {
      ++found;
      p.push_back(static_cast<double>(found) / (i + 1));
    }
  }
  for (int j = 1; j <= kRecallLevels; ++j) {
    // x = j R / 20 - 1 as an exact rational: num / 20.
    const int num = j * relevant - kRecallLevels;
    double value;
    if (num <= 0) {
      value = p[0];  // below (or at) the first hit
    } else {
      const int x1 = std::min(num / kRecallLevels, relevant - 1);
      const int x2 = std::min(x1 + 1, relevant - 1);
      const double dx = static_cast<double>(num - x1 * kRecallLevels) / kRecallLevels;
      value = x1 == x2 ? p[x1] : p[x1] * (1 - dx) + p[x2] * dx;
    }
    s.precision_at_recall[j - 1] = value;
  }
  return s;
}

RetrievalResult EvaluateMatrix(const Labels& labels,
                               std::span<const double> matrix,
                               const RetrievalOptions& options) {
  labels.Validate();
  options.Validate();
  const int n = labels.num_items();
  if (matrix.size() != static_cast<std::size_t>(n) * n) {
    ThrowInvalid("dissimilarity matrix: " + std::to_string(matrix.size()) + " entries for " +
                 std::to_string(n) + " items (expected " + std::to_string(n * n) + ")");
  }
  for (std::size_t i = 0; i < matrix.size(); ++i) {
    if (!std::isfinite(matrix[i])) {
      ThrowInvalid("dissimilarity matrix: entry (" + std::to_string(i / n) + ", " +
                   std::to_string(i % n) + ") is not finite");
    }
  }
  std::vector<QueryResult> results;
  int skipped = 0;
  for (int q = 0; q < n; ++q) {
    const int c = labels.item_class[q];
    const int size = labels.ClassSize(c);
    if (size < options.min_class_size) {
      ++skipped;
      continue;
    }
    std::vector<Entry> list;
    list.reserve(n);
    for (int j = 0; j < n; ++j) {
      if (j == q && options.leave_own_model_out) continue;
      list.push_back({j, matrix[static_cast<std::size_t>(q) * n + j]});
    }
    const int relevant = options.leave_own_model_out ? size - 1 : size;
    results.push_back(ScoreQuery(labels, q, q, std::move(list), relevant, options));
  }
  return Summarise(labels, std::move(results), skipped);
}

RetrievalResult EvaluateRankings(const Labels& labels,
                                 std::span<const QueryRanking> queries,
                                 const RetrievalOptions& options) {
  labels.Validate();
  options.Validate();
  const int n = labels.num_items();
  std::vector<QueryResult> results;
  int skipped = 0;
  for (std::size_t qi = 0; qi < queries.size(); ++qi) {
    const QueryRanking& query = queries[qi];
    const std::string what = "ranking of query " + std::to_string(qi);
    if (query.query_item < 0 || query.query_item >= n)
      ThrowInvalid(what + ": query item " + std::to_string(query.query_item) + " out of range");
    const int c = labels.item_class[query.query_item];
    const int size = labels.ClassSize(c);
    if (size < options.min_class_size) {
      ++skipped;
      continue;
    }
    std::vector<bool> seen(n, false);
    std::vector<Entry> list;
    list.reserve(query.results.size());
    int relevant = 0;
    for (const RankedResult& r : query.results) {
      if (r.item < 0 || r.item >= n)
        ThrowInvalid(what + ": result item " + std::to_string(r.item) + " out of range");
      if (seen[r.item]) ThrowInvalid(what + ": item " + std::to_string(r.item) + " listed twice");
      seen[r.item] = true;
      if (!std::isfinite(r.distance))
        ThrowInvalid(what + ": item " + std::to_string(r.item) + " has a non-finite distance");
      if (r.item == query.query_item && options.leave_own_model_out) continue;
      relevant += labels.item_class[r.item] == c;
      list.push_back({r.item, r.distance});
    }
    const int expected = options.leave_own_model_out ? size - 1 : size;
    if (relevant != expected) {
      ThrowInvalid(what + " (item " + std::to_string(query.query_item) + ", class '" +
                   labels.class_names[c] + "'): the list holds " + std::to_string(relevant) +
                   " of the " + std::to_string(expected) + " relevant items" +
                   (options.leave_own_model_out ? "" : " (the own item is kept)"));
    }
    results.push_back(ScoreQuery(
        labels, static_cast<int>(qi), query.query_item, std::move(list), relevant, options));
  }
  return Summarise(labels, std::move(results), skipped);
}

double RecallAtK(const Labels& labels, const RetrievalResult& result, int k) {
  if (k < 1) ThrowInvalid("RecallAtK: k = " + std::to_string(k) + ": must be >= 1");
  if (result.queries.empty()) return 0;
  std::size_t hits = 0;
  for (const QueryResult& q : result.queries) {
    const int c = labels.item_class.at(static_cast<std::size_t>(q.item));
    const std::size_t depth = std::min(q.ranked_items.size(), static_cast<std::size_t>(k));
    hits += std::any_of(q.ranked_items.begin(),
                        q.ranked_items.begin() + static_cast<std::ptrdiff_t>(depth),
                        [&](int item) { return labels.item_class.at(item) == c; });
  }
  return static_cast<double>(hits) / static_cast<double>(result.queries.size());
}

}  // namespace capgrasp::eval
