#include "capgrasp/features/bag.h"

#include <algorithm>
#include <bit>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

int WordsFor(int bits) { return (bits + 63) / 64; }

void CheckSame(const Bag& a, const Bag& b, const char* what) {
  if (a.num_bits() != b.num_bits())
    ThrowInvalid(std::string(what) + ": bags of " + std::to_string(a.num_bits()) + " and " +
                 std::to_string(b.num_bits()) + " bits");
}

int PopcountAndGeneric(const std::uint64_t* a, const std::uint64_t* b, int words) {
  int s = 0;
  for (int w = 0; w < words; ++w) s += std::popcount(a[w] & b[w]);
  return s;
}

#if defined(__x86_64__) || defined(__i386__)
#define CAPGRASP_HAVE_POPCNT_KERNEL 1
__attribute__((target("popcnt"))) void IntersectAllPopcnt(const std::uint64_t* q,
                                                          const std::uint64_t* bits,
                                                          std::size_t caps,
                                                          int words,
                                                          std::int32_t* out) {
  for (std::size_t c = 0; c < caps; ++c) {
    const std::uint64_t* b = bits + c * words;
    std::uint64_t s = 0;
    for (int w = 0; w < words; ++w)
      s += static_cast<std::uint64_t>(__builtin_popcountll(q[w] & b[w]));
    out[c] = static_cast<std::int32_t>(s);
  }
}
#endif

void IntersectAll(const std::uint64_t* q,
                  const std::uint64_t* bits,
                  std::size_t caps,
                  int words,
                  std::int32_t* out) {
#ifdef CAPGRASP_HAVE_POPCNT_KERNEL
  static const bool has_popcnt = __builtin_cpu_supports("popcnt");
  if (has_popcnt) return IntersectAllPopcnt(q, bits, caps, words, out);
#endif
  for (std::size_t c = 0; c < caps; ++c) out[c] = PopcountAndGeneric(q, bits + c * words, words);
}

bool Better(const CapMatch& a, const CapMatch& b) {
  return a.distance < b.distance || (a.distance == b.distance && a.model < b.model);
}

}  // namespace

Bag::Bag(int num_bits) : num_bits_(num_bits) {
  if (num_bits < 0) ThrowInvalid("Bag: negative size " + std::to_string(num_bits));
  words_.assign(static_cast<std::size_t>(WordsFor(num_bits)), 0);
}

Bag Bag::FromWords(int num_bits, std::vector<std::uint64_t> words) {
  Bag bag(num_bits);
  if (words.size() != bag.words_.size())
    ThrowInvalid("Bag::FromWords: " + std::to_string(words.size()) + " words for " +
                 std::to_string(num_bits) + " bits (expected " + std::to_string(bag.words_.size()) +
                 ")");
  if (num_bits % 64 != 0 && !words.empty() && (words.back() >> (num_bits % 64)) != 0)
    ThrowInvalid("Bag::FromWords: bits set past bit " + std::to_string(num_bits - 1));
  bag.words_ = std::move(words);
  return bag;
}

Bag Bag::FromCodewords(int num_bits, std::span<const int> codewords) {
  Bag bag(num_bits);
  for (int w : codewords) bag.Set(w);
  return bag;
}

void Bag::Set(int bit) {
  if (bit < 0 || bit >= num_bits_)
    ThrowInvalid("Bag::Set: codeword " + std::to_string(bit) + " outside [0, " +
                 std::to_string(num_bits_) + ")");
  words_[bit >> 6] |= std::uint64_t{1} << (bit & 63);
}

bool Bag::Test(int bit) const {
  if (bit < 0 || bit >= num_bits_) return false;
  return (words_[bit >> 6] >> (bit & 63)) & 1;
}

int Bag::Count() const {
  int s = 0;
  for (std::uint64_t w : words_) s += std::popcount(w);
  return s;
}

Bag& Bag::operator|=(const Bag& other) {
  CheckSame(*this, other, "Bag |=");
  for (std::size_t w = 0; w < words_.size(); ++w) words_[w] |= other.words_[w];
  return *this;
}

Bag& Bag::operator&=(const Bag& other) {
  CheckSame(*this, other, "Bag &=");
  for (std::size_t w = 0; w < words_.size(); ++w) words_[w] &= other.words_[w];
  return *this;
}

int IntersectionCount(const Bag& a, const Bag& b) {
  CheckSame(a, b, "IntersectionCount");
  return PopcountAndGeneric(a.words().data(), b.words().data(), static_cast<int>(a.words().size()));
}

int UnionCount(const Bag& a, const Bag& b) {
  CheckSame(a, b, "UnionCount");
  int s = 0;
  for (std::size_t w = 0; w < a.words().size(); ++w)
    s += std::popcount(a.words()[w] | b.words()[w]);
  return s;
}

double JaccardDistance(const Bag& a, const Bag& b) {
  return JaccardFromCounts(IntersectionCount(a, b), UnionCount(a, b));
}

std::vector<int> WordCounts(std::span<const Bag> bags, const char* what) {
  if (bags.empty()) ThrowInvalid(std::string(what) + ": no bags");
  std::vector<int> counts(static_cast<std::size_t>(bags[0].num_bits()), 0);
  for (const Bag& b : bags) {
    CheckSame(bags[0], b, what);
    for (std::size_t w = 0; w < b.words().size(); ++w) {
      for (std::uint64_t x = b.words()[w]; x; x &= x - 1)
        ++counts[w * 64 + static_cast<std::size_t>(std::countr_zero(x))];
    }
  }
  return counts;
}

Bag WordsInAtLeast(std::span<const Bag> bags, int min_count) {
  if (min_count < 1)
    ThrowInvalid("WordsInAtLeast: min_count " + std::to_string(min_count) + " < 1");
  if (bags.empty()) ThrowInvalid("WordsInAtLeast: no bags");
  Bag out(bags[0].num_bits());
  if (min_count == 1) {
    for (const Bag& b : bags) out |= b;
    return out;
  }
  const int need = std::min<int>(min_count, static_cast<int>(bags.size()));
  const std::vector<int> counts = WordCounts(bags, "WordsInAtLeast");
  for (std::size_t w = 0; w < counts.size(); ++w)
    if (counts[w] >= need) out.Set(static_cast<int>(w));
  return out;
}

Bag MakeCap(std::span<const Bag> view_bags, int center_view, double omega_sr, int min_views) {
  if (view_bags.size() != static_cast<std::size_t>(kNumViews))
    ThrowInvalid("MakeCap: need the bags of all " + std::to_string(kNumViews) + " views, got " +
                 std::to_string(view_bags.size()));
  std::vector<Bag> members;
  for (int m : CapMembers(center_view, omega_sr)) members.push_back(view_bags[m]);
  return WordsInAtLeast(members, min_views);
}

CapSet MakeCapSet(std::span<const Bag> view_bags, double omega_sr, int min_views) {
  CapSet set;
  set.omega_sr = omega_sr;
  const bool whole_sphere = CapMembers(0, omega_sr).size() == static_cast<std::size_t>(kNumViews);
  const int centres = whole_sphere ? 1 : kNumViews;
  for (int v = 0; v < centres; ++v) set.caps.push_back(MakeCap(view_bags, v, omega_sr, min_views));
  return set;
}

CapSet MakeCapSet(std::span<const Bag> view_bags, SolidAngle omega, int min_views) {
  return MakeCapSet(view_bags, Steradians(omega), min_views);
}

double Distance(const CapSet& set, const Bag& query) {
  double best = 1.0;
  for (const Bag& cap : set.caps) best = std::min(best, JaccardDistance(cap, query));
  return best;
}

double Distance(const CapSet& a, const CapSet& b) {
  double best = 1.0;
  for (const Bag& cap : b.caps) best = std::min(best, Distance(a, cap));
  return best;
}

int BestView(const CapSet& set, const Bag& query) {
  int best = 0, shared = -1;
  for (std::size_t i = 0; i < set.caps.size(); ++i) {
    const int s = IntersectionCount(set.caps[i], query);
    if (s > shared) {
      shared = s;
      best = set.CenterView(static_cast<int>(i));
    }
  }
  return best;
}

CapIndex::CapIndex(int num_bits) : num_bits_(num_bits), words_per_cap_(WordsFor(num_bits)) {
  if (num_bits < 1)
    ThrowInvalid("CapIndex: num_bits must be >= 1, got " + std::to_string(num_bits));
}

int CapIndex::Add(const CapSet& set) {
  if (set.caps.empty()) ThrowInvalid("CapIndex::Add: empty CapSet");
  if (caps_per_model_ == 0) caps_per_model_ = static_cast<int>(set.caps.size());
  if (static_cast<int>(set.caps.size()) != caps_per_model_)
    ThrowInvalid("CapIndex::Add: CapSet of " + std::to_string(set.caps.size()) +
                 " caps in an index of " + std::to_string(caps_per_model_) + " caps per model");
  model_first_cap_.push_back(static_cast<std::int32_t>(counts_.size()));
  for (const Bag& cap : set.caps) {
    if (cap.num_bits() != num_bits_)
      ThrowInvalid("CapIndex::Add: bag of " + std::to_string(cap.num_bits()) +
                   " bits in an index of " + std::to_string(num_bits_));
    bits_.insert(bits_.end(), cap.words().begin(), cap.words().end());
    counts_.push_back(cap.Count());
  }
  return size() - 1;
}

void CapIndex::Accumulate(const Bag& query, std::vector<CapMatch>* matches) const {
  if (query.num_bits() != num_bits_)
    ThrowInvalid("CapIndex: query bag of " + std::to_string(query.num_bits()) +
                 " bits against an index of " + std::to_string(num_bits_));
  const std::size_t caps = counts_.size();
  std::vector<std::int32_t> inter(caps);
  IntersectAll(query.words().data(), bits_.data(), caps, words_per_cap_, inter.data());
  const int qn = query.Count();
  const int per = caps_per_model_;
  for (int m = 0; m < size(); ++m) {
    CapMatch& match = (*matches)[m];
    const std::size_t first = static_cast<std::size_t>(m) * per;
    for (int c = 0; c < per; ++c) {
      const int i = inter[first + c];
      const double d = JaccardFromCounts(i, qn + counts_[first + c] - i);
      match.distance = std::min(match.distance, d);
      const int view = per == 1 ? 0 : c;
      if (i > match.shared_words || (i == match.shared_words && view < match.best_view)) {
        match.shared_words = i;
        match.best_view = view;
      }
    }
  }
}

std::vector<CapMatch> CapIndex::MatchAll(const Bag& query) const {
  std::vector<CapMatch> out(static_cast<std::size_t>(size()));
  for (int m = 0; m < size(); ++m) out[m] = {m, 1.0, 0, -1};
  Accumulate(query, &out);
  for (auto& m : out) m.shared_words = std::max(0, m.shared_words);
  return out;
}

std::vector<CapMatch> CapIndex::MatchAll(const CapSet& query) const {
  std::vector<CapMatch> out(static_cast<std::size_t>(size()));
  for (int m = 0; m < size(); ++m) out[m] = {m, 1.0, 0, -1};
  for (const Bag& cap : query.caps) Accumulate(cap, &out);
  for (auto& m : out) m.shared_words = std::max(0, m.shared_words);
  return out;
}

namespace {
std::vector<CapMatch> TopK(std::vector<CapMatch> all, int k, int exclude_model) {
  if (exclude_model >= 0 && exclude_model < static_cast<int>(all.size()))
    all.erase(all.begin() + exclude_model);
  const std::size_t kk =
      std::min<std::size_t>(static_cast<std::size_t>(std::max(0, k)), all.size());
  std::partial_sort(all.begin(), all.begin() + kk, all.end(), Better);
  all.resize(kk);
  return all;
}
}  // namespace

std::vector<CapMatch> CapIndex::Search(const Bag& query, int k, int exclude_model) const {
  return TopK(MatchAll(query), k, exclude_model);
}

std::vector<CapMatch> CapIndex::Search(const CapSet& query, int k, int exclude_model) const {
  return TopK(MatchAll(query), k, exclude_model);
}

}  // namespace capgrasp
