// Request parsing of the query server: every kind of bad input gets its problem class and
// names the field; valid input arrives in SI units, undistorted, with its pose.
#include "capgrasp/serve/request.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capgrasp/plan/pipeline.h"
#include "capgrasp/serve/problem.h"

namespace capgrasp::serve {
namespace {

using Json = nlohmann::json;

std::string Png(const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  cv::imencode(".png", image, bytes);
  return std::string(bytes.begin(), bytes.end());
}

cv::Mat Depth(int w = 64, int h = 48, std::uint16_t mm = 600) {
  cv::Mat d(h, w, CV_16UC1, cv::Scalar(0));
  d(cv::Rect(w / 4, h / 4, w / 2, h / 2)).setTo(mm);
  return d;
}

Json Image(const std::string& data, int w = 64, int h = 48) {
  return {
      {"data", EncodeBase64(data)},
      {"camera_info",
       {{"width", w}, {"height", h}, {"K", {50.0, 0.0, 31.5, 0.0, 50.0, 23.5, 0.0, 0.0, 1.0}}}}};
}

Json Valid() {
  return {{"k", 2}, {"top_n", 4}, {"frame_id", "base_link"}, {"images", {Image(Png(Depth()))}}};
}

// The problem class and field of the error that parsing `request` throws.
std::pair<ProblemClass, std::string> Fault(const Json& request, const Limits& limits = {}) {
  try {
    ParseJsonRequest(request.dump(), limits);
  } catch (const RequestError& e) {
    return {e.problem(), e.field()};
  }
  ADD_FAILURE() << "no error for " << request.dump().substr(0, 200);
  return {ProblemClass::kMalformed, "<none>"};
}

TEST(Request, ValidJsonRequest) {
  Json j = Valid();
  j["images"][0]["camera_to_world"] = {{"position", {0.1, 0.2, 0.3}},
                                       {"orientation", {0.0, 0.0, 0.0, 1.0}}};
  j["crosstest"] = "live";
  j["workspace"] = {{"min_m", {-1, -1, -1}}, {"max_m", {1, 1, 1}}};
  EXPECT_TRUE(ParseJsonRequest(j.dump(), {}).options.seat_on_scan);  // the default
  j["seat"] = false;
  const PlanRequest r = ParseJsonRequest(j.dump(), {});
  EXPECT_FALSE(r.options.seat_on_scan);
  ASSERT_EQ(r.images.size(), 1u);
  EXPECT_EQ(r.options.k, 2);
  EXPECT_EQ(r.options.top_n, 4);
  EXPECT_EQ(r.frame_id, "base_link");
  EXPECT_EQ(r.options.crosstest, plan::CrossTestSource::kLive);
  ASSERT_TRUE(r.options.workspace.has_value());
  // Cross-test x fit unless the request asks for another ranking.
  EXPECT_EQ(r.options.ranking, plan::Ranking::kCrossTestFit);
  j["ranking"] = "hedged";
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.ranking, plan::Ranking::kHedged);
  j["ranking"] = "crosstest";
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.ranking, plan::Ranking::kCrossTest);
  j["ranking"] = "crosstest_fit";
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.ranking, plan::Ranking::kCrossTestFit);
  j["ranking"] = "best";
  EXPECT_THROW(ParseJsonRequest(j.dump(), {}), RequestError);
  j.erase("ranking");
  // Grasps the scan check passes over demoted, and no extension of k on a poor fit, unless the
  // request says otherwise.
  EXPECT_EQ(r.options.scan_check, plan::ScanCheck::kDemote);
  EXPECT_EQ(r.options.extend_k, 0);
  j["scan_check"] = "drop";
  j["extend_k"] = 5;
  j["extend_below_inlier"] = 0.4;
  const PlanRequest asked = ParseJsonRequest(j.dump(), {});
  EXPECT_EQ(asked.options.scan_check, plan::ScanCheck::kDrop);
  EXPECT_EQ(asked.options.extend_k, 5);
  EXPECT_DOUBLE_EQ(asked.options.extend_below_inlier, 0.4);
  j.erase("scan_check");
  j.erase("extend_k");
  j.erase("extend_below_inlier");
  // Scan grasps when the neighbours fit poorly, unless the request says otherwise.
  EXPECT_EQ(r.options.scan_grasps, 5);
  EXPECT_DOUBLE_EQ(r.options.scan_grasps_below_inlier, 0.5);
  j["scan_grasps"] = 0;
  j["scan_grasps_below_inlier"] = 2;
  const PlanRequest none = ParseJsonRequest(j.dump(), {});
  EXPECT_EQ(none.options.scan_grasps, 0);
  EXPECT_DOUBLE_EQ(none.options.scan_grasps_below_inlier, 2.0);
  j.erase("scan_grasps");
  j.erase("scan_grasps_below_inlier");
  // No model left out unless the request names one.
  EXPECT_FALSE(r.options.exclude_model_id.has_value());
  j["exclude_model_id"] = 7;
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.exclude_model_id, 7);
  j.erase("exclude_model_id");
  // Geometric verification unless the request turns it off.
  ASSERT_TRUE(r.options.verify.has_value());
  EXPECT_EQ(r.options.verify->top_k, 20);
  j["verify"] = true;
  ASSERT_TRUE(ParseJsonRequest(j.dump(), {}).options.verify.has_value());
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.verify->top_k, 20);
  j["verify_top_k"] = 30;
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.verify->top_k, 30);
  // The live cross-tests' analysis: static unless asked for.
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.crosstest_analysis, GraspAnalysis::kStatic);
  j["crosstest_analysis"] = "dynamic";
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).options.crosstest_analysis, GraspAnalysis::kDynamic);
  j.erase("verify_top_k");
  j["verify"] = false;
  EXPECT_FALSE(ParseJsonRequest(j.dump(), {}).options.verify.has_value());
  const DepthFrame& f = r.images[0].frame;
  EXPECT_EQ(f.depth_mm.type(), CV_16UC1);
  EXPECT_EQ(f.depth_mm.at<std::uint16_t>(24, 32), 600);
  EXPECT_DOUBLE_EQ(f.intrinsics.fx, 50.0);
  EXPECT_NEAR((f.camera_to_world.translation() - Eigen::Vector3d(0.1, 0.2, 0.3)).norm(), 0, 1e-12);
}

TEST(Request, DepthScaleAndFloatTiff) {
  // YCB-Video's unit: 1e-4 m per count: 6000 counts are 600 mm.
  Json j = Valid();
  j["images"][0] = Image(Png(Depth(64, 48, 6000)));
  j["images"][0]["depth_scale"] = 1e-4;
  EXPECT_EQ(ParseJsonRequest(j.dump(), {}).images[0].frame.depth_mm.at<std::uint16_t>(24, 32), 600);
  // 32-bit float metres, NaN = no reading.
  cv::Mat metres(48, 64, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  metres(cv::Rect(10, 10, 20, 20)).setTo(0.75f);
  std::vector<unsigned char> tiff;
  ASSERT_TRUE(cv::imencode(".tiff", metres, tiff));
  j["images"][0] = Image(std::string(tiff.begin(), tiff.end()));
  const cv::Mat mm = ParseJsonRequest(j.dump(), {}).images[0].frame.depth_mm;
  EXPECT_EQ(mm.at<std::uint16_t>(15, 15), 750);
  EXPECT_EQ(mm.at<std::uint16_t>(0, 0), 0);
}

TEST(Request, PlumbBobIsUndistorted) {
  Json j = Valid();
  j["images"][0]["camera_info"]["distortion_model"] = "plumb_bob";
  j["images"][0]["camera_info"]["D"] = {0.0, 0.0, 0.0, 0.0, 0.0};
  const cv::Mat same = ParseJsonRequest(j.dump(), {}).images[0].frame.depth_mm;
  EXPECT_EQ(cv::countNonZero(same != Depth()), 0);  // zero coefficients: unchanged
  j["images"][0]["camera_info"]["D"] = {-0.4, 0.1, 0.0, 0.0, 0.0};
  const cv::Mat undistorted = ParseJsonRequest(j.dump(), {}).images[0].frame.depth_mm;
  EXPECT_GT(cv::countNonZero(undistorted != Depth()), 0);
  // Nearest-pixel remapping: no depth other than the two present is invented.
  for (int v = 0; v < undistorted.rows; ++v)
    for (int u = 0; u < undistorted.cols; ++u) {
      const auto d = undistorted.at<std::uint16_t>(v, u);
      EXPECT_TRUE(d == 0 || d == 600) << d;
    }
}

TEST(Request, EachKindOfBadInputNamesItsField) {
  using P = ProblemClass;
  auto expect = [](const Json& j, P problem, const std::string& field, const Limits& l = {}) {
    const auto [p, f] = Fault(j, l);
    EXPECT_EQ(static_cast<int>(p), static_cast<int>(problem)) << j.dump().substr(0, 160);
    EXPECT_EQ(f, field) << j.dump().substr(0, 160);
  };
  {
    try {
      ParseJsonRequest("{\"images\": [", {});
      ADD_FAILURE() << "malformed JSON accepted";
    } catch (const RequestError& e) {
      EXPECT_EQ(e.problem(), P::kMalformed);
    }
  }
  Json j = Valid();
  j.erase("images");
  expect(j, P::kMalformed, "images");
  j = Valid();
  j["seat"] = 1;
  expect(j, P::kMalformed, "seat");
  j = Valid();
  j["images"][0].erase("camera_info");
  expect(j, P::kMalformed, "images[0].camera_info");
  j = Valid();
  j["images"][0]["camera_info"].erase("K");
  expect(j, P::kMalformed, "images[0].camera_info.K");
  // Non-finite: JSON has no NaN or infinity; what a serialiser writes for them (null, a
  // string, an overflowing literal) is refused as malformed, naming the entry where it can.
  j = Valid();
  j["images"][0]["camera_info"]["K"][0] = nullptr;
  expect(j, P::kMalformed, "images[0].camera_info.K[0]");
  j = Valid();
  j["images"][0]["camera_info"]["K"][4] = "NaN";
  expect(j, P::kMalformed, "images[0].camera_info.K[4]");
  {
    std::string text = Valid().dump();
    const std::size_t at = text.find("[50.0");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 5, "[1e999");
    try {
      ParseJsonRequest(text, {});
      ADD_FAILURE() << "infinite focal length accepted";
    } catch (const RequestError& e) {
      EXPECT_EQ(e.problem(), P::kMalformed);
    }
  }
  j = Valid();
  j["images"][0]["camera_info"]["K"][0] = -5.0;
  expect(j, P::kUnprocessable, "images[0].camera_info.K");
  j = Valid();
  j["images"][0]["camera_info"]["width"] = 65;
  expect(j, P::kUnprocessable, "images[0].camera_info");
  j = Valid();
  j["images"][0]["data"] = EncodeBase64(Png(cv::Mat(48, 64, CV_8UC1, cv::Scalar(9))));
  expect(j, P::kMalformed, "images[0].data");  // 8-bit PNG
  j = Valid();
  const std::string png = Png(Depth());
  j["images"][0]["data"] = EncodeBase64(png.substr(0, png.size() / 2));
  expect(j, P::kMalformed, "images[0].data");  // truncated
  j = Valid();
  j["images"][0]["data"] = "not base64!";
  expect(j, P::kMalformed, "images[0].data");
  j = Valid();
  j["images"][0]["camera_to_world"] = {
      {"matrix", {2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}};
  expect(j, P::kUnprocessable, "images[0].camera_to_world.matrix");  // non-rigid
  j = Valid();
  j["images"][0]["camera_to_world"] = {{"position", {0, 0, 0}}, {"orientation", {0, 0, 0, 2}}};
  expect(j, P::kUnprocessable, "images[0].camera_to_world.orientation");
  j = Valid();
  j["images"].push_back(j["images"][0]);
  expect(j, P::kMalformed, "images[0].camera_to_world");  // two images, no poses
  j = Valid();
  j["images"] = Json::array();
  for (int i = 0; i < 3; ++i) j["images"].push_back(Image(Png(Depth())));
  expect(j, P::kTooLarge, "images", Limits{.max_images = 2});
  j = Valid();
  expect(j, P::kTooLarge, "images[0].data", Limits{.max_image_width = 32, .max_image_height = 32});
  j = Valid();
  j["k"] = 0;
  expect(j, P::kUnprocessable, "k");
  j = Valid();
  j["k"] = "three";
  expect(j, P::kMalformed, "k");
  j = Valid();
  j["crosstest"] = "maybe";
  expect(j, P::kUnprocessable, "crosstest");
  j = Valid();
  j["ranking"] = "best";
  expect(j, P::kUnprocessable, "ranking");
  j.erase("ranking");
  j["extend_k"] = 65;
  expect(j, P::kUnprocessable, "extend_k");
  j.erase("extend_k");
  j["extend_below_inlier"] = 1.5;
  expect(j, P::kUnprocessable, "extend_below_inlier");
  j.erase("extend_below_inlier");
  j["scan_grasps"] = 101;
  expect(j, P::kUnprocessable, "scan_grasps");
  j["scan_grasps"] = "five";
  expect(j, P::kMalformed, "scan_grasps");
  j.erase("scan_grasps");
  j["scan_grasps_below_inlier"] = -0.1;
  expect(j, P::kUnprocessable, "scan_grasps_below_inlier");
  j.erase("scan_grasps_below_inlier");
  j["exclude_model_id"] = 0;
  expect(j, P::kUnprocessable, "exclude_model_id");
  j["exclude_model_id"] = "mug";
  expect(j, P::kMalformed, "exclude_model_id");
  j.erase("exclude_model_id");
  j["scan_check"] = "ignore";
  expect(j, P::kUnprocessable, "scan_check");
  j = Valid();
  j["ranking"] = 1;
  expect(j, P::kMalformed, "ranking");
  j = Valid();
  j["crosstest"] = "live";
  j["crosstest_analysis"] = "wobbly";
  expect(j, P::kUnprocessable, "crosstest_analysis");
  j = Valid();
  j["crosstest_analysis"] = "dynamic";  // with the stored cross-tests
  expect(j, P::kUnprocessable, "crosstest_analysis");
  j = Valid();
  j["verify"] = "yes";
  expect(j, P::kMalformed, "verify");
  j = Valid();
  j["verify"] = true;
  j["verify_top_k"] = 0;
  expect(j, P::kUnprocessable, "verify_top_k");
  j = Valid();
  j["verify"] = false;
  j["verify_top_k"] = 10;
  expect(j, P::kUnprocessable, "verify_top_k");
  j = Valid();
  j["workspace"] = {{"min_m", {0, 0, 0}}, {"max_m", {0, 1, 1}}};
  expect(j, P::kUnprocessable, "workspace");
  j = Valid();
  j["images"][0]["mask"] = EncodeBase64(Png(cv::Mat(10, 10, CV_8UC1, cv::Scalar(1))));
  expect(j, P::kUnprocessable, "images[0].mask");
  j = Valid();
  j["images"][0]["box"] = {{"x", 60}, {"y", 0}, {"width", 10}, {"height", 5}};
  expect(j, P::kUnprocessable, "images[0].box.width");
  j = Valid();
  j["images"][0]["depth_scale"] = 0;
  expect(j, P::kUnprocessable, "images[0].depth_scale");
  j = Valid();
  j["images"][0]["camera_info"]["distortion_model"] = "fisheye";
  expect(j, P::kUnprocessable, "images[0].camera_info.distortion_model");
}

TEST(Request, MultipartPartsByName) {
  Json j = Valid();
  j["images"][0].erase("data");
  j["images"][0]["part"] = "depth0";
  const std::string text = j.dump();
  const std::string png = Png(Depth());
  std::map<std::string, Part> parts = {{"request", {"application/json", text}},
                                       {"depth0", {"image/png", png}}};
  EXPECT_EQ(ParseMultipartRequest(parts, {}).images.size(), 1u);
  parts.erase("depth0");
  try {
    ParseMultipartRequest(parts, {});
    ADD_FAILURE() << "a missing part accepted";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.field(), "images[0].part");
  }
  parts.erase("request");
  try {
    ParseMultipartRequest(parts, {});
    ADD_FAILURE() << "no request part accepted";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.field(), "request");
  }
}

TEST(Request, Base64RoundTrip) {
  for (const std::string& s :
       std::vector<std::string>{"", "a", "ab", "abc", "abcd", std::string("\0\xff\x10", 3)})
    EXPECT_EQ(DecodeBase64(EncodeBase64(s), "f"), s);
  EXPECT_EQ(EncodeBase64("Man"), "TWFu");
  EXPECT_EQ(DecodeBase64("TWE=", "f"), "Ma");
  EXPECT_THROW(DecodeBase64("TWE", "f"), RequestError);
  EXPECT_THROW(DecodeBase64("TW=E", "f"), RequestError);
}

TEST(Problem, StatusesAndShape) {
  EXPECT_EQ(ProblemFor(RequestError(ProblemClass::kMalformed, "k", "x")).status, 400);
  EXPECT_EQ(ProblemFor(RequestError(ProblemClass::kTooLarge, "images", "x")).status, 413);
  const Problem p = ProblemFor(RequestError(ProblemClass::kUnprocessable, "images[0].K", "bad"));
  EXPECT_EQ(p.status, 422);
  const Json j = p.ToJson();
  EXPECT_EQ(j["field"], "images[0].K");
  EXPECT_EQ(j["status"], 422);
  EXPECT_TRUE(j.contains("type") && j.contains("title") && j.contains("detail"));
  EXPECT_EQ(ProblemFor(Error(ErrorKind::kInvalidInput, "segmentation empty")).status, 422);
  EXPECT_EQ(ProblemFor(plan::DeadlineError("late")).status, 503);
  const Problem internal = ProblemFor(Error(ErrorKind::kDatabase, "secret path /x/y"));
  EXPECT_EQ(internal.status, 500);
  EXPECT_EQ(internal.detail.find("secret"), std::string::npos);  // logged, not answered
  EXPECT_EQ(ProblemFor(std::runtime_error("boom")).status, 500);
}

}  // namespace
}  // namespace capgrasp::serve
