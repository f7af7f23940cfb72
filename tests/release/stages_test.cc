#include <gtest/gtest.h>

#include "capgrasp/release/builder.h"
#include "capgrasp/release/stage.h"
#include "capgrasp/util/error.h"

namespace capgrasp::release {
namespace {

// Stage names are stored in every release (model_stages.stage, rejects.stage).
TEST(Stages, RegistryHoldsTheStoredNamesInPipelineOrder) {
  EXPECT_EQ(AllStages(),
            (std::vector<std::string>{"ingest",
                                      "render",
                                      "features",
                                      "codebook",
                                      "bags",
                                      "priors",
                                      "grasps",
                                      "neighbours",
                                      "crosstests"}));
  EXPECT_EQ(FindStage("codebook").scope(), StageScope::kGlobal);
  EXPECT_EQ(FindStage("bags").scope(), StageScope::kPerModel);
  const std::vector<std::string_view> bags_deps = FindStage("bags").depends_on();
  EXPECT_EQ(bags_deps, (std::vector<std::string_view>{"features", "codebook"}));
  // Each dependency runs earlier.
  std::vector<std::string_view> seen;
  for (const auto& stage : Stages()) {
    for (const auto dep : stage->depends_on())
      EXPECT_NE(std::find(seen.begin(), seen.end(), dep), seen.end())
          << stage->name() << " depends on " << dep;
    seen.push_back(stage->name());
  }
}

TEST(Stages, ParseStagesOrdersAndRejectsUnknownNames) {
  EXPECT_EQ(ParseStages("bags,ingest,bags"), (std::vector<std::string>{"ingest", "bags"}));
  EXPECT_EQ(ParseStages("all"), AllStages());
  try {
    ParseStages("ingest,neighbors");
    FAIL() << "an unknown stage was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("'neighbors'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("known: ingest, render"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace capgrasp::release
