// Binary bags of codewords and the Cap / CapSet descriptors of the seed paper (II-B, II-C).
//
// A Bag is the set of codewords present in a view (presence, not counts) as a fixed-width
// bitset: bit w of words()[w / 64] is codeword w. Cap_Omega(v) = OR of the bags of the views
// in the cap of Omega around view v (CapMembers); a CapSet holds the caps of all 60 centre
// views (one cap when every cap holds all 60 views, Omega = 4pi).
// Distances: Jaccard distance (eq. 3) J(A, B) = (|A u B| - |A n B|) / |A u B|, with
// J(empty, empty) = 1: two featureless caps share no evidence of similarity, so they must not
// rank as identical. Cap to CapSet: minimum over the set (eq. 1); CapSet to CapSet: minimum
// over pairs (eq. 2). The best centre view is eq. 4: most shared words, ties to lower index.
// CapIndex: many models' CapSets at one Omega in one contiguous bit array; a query is one pass
// of AND + popcount over all caps (|A u B| = |A| + |B| - |A n B|), O(caps x words), using the
// popcnt instruction when the CPU has it (runtime check; the library is built for baseline
// x86-64). Bags, CapSets and a built CapIndex are values; concurrent const calls are safe.
// An option beyond the paper (measured against it, never the default): caps that keep only the
// words seen in at least `min_views` of their member views (a 4pi cap ORs 60 views and
// saturates).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "capgrasp/views/viewpoints.h"

namespace capgrasp {

class Bag {
 public:
  Bag() = default;
  explicit Bag(int num_bits);
  // Bits from 64-bit words (little-endian bit order); bits past num_bits must be zero.
  static Bag FromWords(int num_bits, std::vector<std::uint64_t> words);
  // The bag of a view: codeword indices in [0, num_bits) (repeats allowed).
  static Bag FromCodewords(int num_bits, std::span<const int> codewords);

  int num_bits() const { return num_bits_; }
  const std::vector<std::uint64_t>& words() const { return words_; }
  void Set(int bit);
  bool Test(int bit) const;
  int Count() const;  // number of codewords present
  bool Empty() const { return Count() == 0; }
  Bag& operator|=(const Bag& other);  // both of the same num_bits
  Bag& operator&=(const Bag& other);  // both of the same num_bits
  bool operator==(const Bag& other) const = default;

 private:
  int num_bits_ = 0;
  std::vector<std::uint64_t> words_;
};

int IntersectionCount(const Bag& a, const Bag& b);
int UnionCount(const Bag& a, const Bag& b);
// Eq. 3, in [0, 1]; 1 for two empty bags.
double JaccardDistance(const Bag& a, const Bag& b);
// Jaccard distance from the counts (|A n B|, |A u B|): the one formula used everywhere.
inline double JaccardFromCounts(int intersection, int union_count) {
  return union_count == 0 ? 1.0 : static_cast<double>(union_count - intersection) / union_count;
}

// The words present in at least min(min_count, bags.size()) of `bags` (min_count 1: the OR).
// Throws for min_count < 1, no bags, or bags of different sizes.
Bag WordsInAtLeast(std::span<const Bag> bags, int min_count);

// Per word, in how many of `bags` it is present. Throws (naming `what`) for no bags or bags of
// different sizes.
std::vector<int> WordCounts(std::span<const Bag> bags, const char* what);

// The words of view_bags[m] for m in CapMembers(center, omega_sr) present in at least
// min(min_views, members) of them (1: the paper's OR). view_bags: the 60 views' bags.
Bag MakeCap(std::span<const Bag> view_bags, int center_view, double omega_sr, int min_views = 1);

struct CapSet {
  double omega_sr = 0;
  std::vector<Bag> caps;  // caps[v] = Cap(v) for the 60 views, or one cap (Omega = 4pi)
  // Centre view of caps[i] (i for 60 caps; 0 for the single 4pi cap).
  int CenterView(int i) const { return caps.size() == 1 ? 0 : i; }
};
CapSet MakeCapSet(std::span<const Bag> view_bags, double omega_sr, int min_views = 1);
CapSet MakeCapSet(std::span<const Bag> view_bags, SolidAngle omega, int min_views = 1);

// Eq. 1: min over the set of JaccardDistance(cap, query).
double Distance(const CapSet& set, const Bag& query);
// Eq. 2: min over pairs.
double Distance(const CapSet& a, const CapSet& b);
// Eq. 4: centre view of the cap sharing most words with `query` (ties: lower view index).
int BestView(const CapSet& set, const Bag& query);

struct CapMatch {
  int model = -1;         // index in the CapIndex (order of Add)
  double distance = 1.0;  // eq. 1 (or eq. 2 for a CapSet query)
  int best_view = 0;      // eq. 4
  int shared_words = 0;   // |query n cap(best_view)|
};

class CapIndex {
 public:
  // All CapSets added must have bags of num_bits bits and the same number of caps.
  explicit CapIndex(int num_bits);
  // Appends one model's CapSet; returns its model index (0, 1, ...).
  int Add(const CapSet& set);
  int size() const { return static_cast<int>(model_first_cap_.size()); }
  int num_bits() const { return num_bits_; }
  int caps_per_model() const { return caps_per_model_; }

  // The k nearest models to a query cap (eq. 1, eq. 4), by (distance, model index);
  // exclude_model >= 0 leaves that model out (the query's own model).
  std::vector<CapMatch> Search(const Bag& query, int k, int exclude_model = -1) const;
  // The same for a query CapSet (eq. 2; best_view: the database cap sharing most words with
  // any query cap, ties to the lower view index).
  std::vector<CapMatch> Search(const CapSet& query, int k, int exclude_model = -1) const;
  // Every model's match, in model order (full ranked lists for the evaluation).
  std::vector<CapMatch> MatchAll(const Bag& query) const;
  std::vector<CapMatch> MatchAll(const CapSet& query) const;

 private:
  void Accumulate(const Bag& query, std::vector<CapMatch>* matches) const;

  int num_bits_;
  int words_per_cap_;
  int caps_per_model_ = 0;
  std::vector<std::uint64_t> bits_;   // caps x words_per_cap
  std::vector<std::int32_t> counts_;  // |cap|
  std::vector<std::int32_t> model_first_cap_;
};

}  // namespace capgrasp
