// Typed reads and writes of the shape-matching tables (schema/002_features.sql): per-view SIFT
// features, the codebook, and per-view binary bags. Each model's features (or bags) are
// written in one transaction together with its stage mark in model_stages ("features",
// "bags"); a rerun for the same model replaces its rows. Saving a codebook replaces the one
// row and clears every bag and "bags" mark (bags depend on the codebook).
// Free functions over a Database used by one thread at a time (see sqlite.h); blobs are
// checked against their shape columns on load (Error(kDatabase) naming the row).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/features/sift.h"
#include "capgrasp/store/sqlite.h"

namespace capgrasp::store {

inline constexpr const char* kFeaturesStage = "features";
inline constexpr const char* kBagsStage = "bags";

// The features of one model's views (view_index in [0, 60) each, distinct) and the
// "features" stage mark with `seconds`.
void InsertViewFeatures(Database& db,
                        std::int64_t model_id,
                        const std::vector<ViewFeatures>& views,
                        double seconds);
// One model's features, by view_index ascending (empty when none stored).
std::vector<ViewFeatures> LoadViewFeatures(Database& db, std::int64_t model_id);
// Every model's features, by model id then view index.
std::map<std::int64_t, std::vector<ViewFeatures>> LoadAllViewFeatures(Database& db);

void SaveCodebook(Database& db, const Codebook& codebook);
std::optional<Codebook> LoadCodebook(Database& db);

struct ViewBag {
  int view_index = 0;
  Bag bag;
};
void InsertViewBags(Database& db,
                    std::int64_t model_id,
                    const std::vector<ViewBag>& bags,
                    double seconds);
std::vector<ViewBag> LoadViewBags(Database& db, std::int64_t model_id);
std::map<std::int64_t, std::vector<ViewBag>> LoadAllViewBags(Database& db);

}  // namespace capgrasp::store
