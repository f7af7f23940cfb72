#include "capgrasp/views/sensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <opencv2/imgcodecs.hpp>

#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp {
namespace {

// A 4 x 4 m plate with its top face at z = 0, seen from 1 m straight above.
class SensorTest : public ::testing::Test {
 protected:
  SensorTest() {
    Mesh plate = MakeBox({4, 4, 0.01});
    plate.Transform(Eigen::Affine3d(Eigen::Translation3d(0, 0, -0.005)));
    scene_ = std::make_unique<EmbreeScene>(plate);
  }
  static Eigen::Isometry3d Above() {
    return LookAt({0, 0, 1}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  }
  static Eigen::Isometry3d Tilted(double deg) {
    const double a = deg * std::numbers::pi / 180;
    return LookAt({std::sin(a), 0, std::cos(a)}, Eigen::Vector3d::Zero());
  }
  // Narrow field of view: every pixel sees the plate at nearly the same angle.
  static PinholeIntrinsics Narrow(int side = 200) {
    return {.width = side,
            .height = side,
            .fx = 2000,
            .fy = 2000,
            .cx = (side - 1) / 2.0,
            .cy = (side - 1) / 2.0};
  }
  std::unique_ptr<EmbreeScene> scene_;
};

void Stats(const cv::Mat& mm, double* mean, double* sigma, double* missing) {
  double sum = 0, sum2 = 0;
  int n = 0, zeros = 0;
  for (int v = 0; v < mm.rows; ++v) {
    for (int u = 0; u < mm.cols; ++u) {
      const int z = mm.at<std::uint16_t>(v, u);
      if (z == 0) {
        ++zeros;
        continue;
      }
      sum += z;
      sum2 += double(z) * z;
      ++n;
    }
  }
  *mean = n ? sum / n : 0;
  *sigma = n ? std::sqrt(std::max(0.0, sum2 / n - *mean * *mean)) : 0;
  *missing = double(zeros) / (mm.rows * mm.cols);
}

TEST_F(SensorTest, IdealSensorGivesMillimetres) {
  const cv::Mat mm = RenderSensorView(*scene_, Narrow(64), Above(), {}, 2);
  ASSERT_EQ(mm.type(), CV_16UC1);
  double mean, sigma, missing;
  Stats(mm, &mean, &sigma, &missing);
  EXPECT_EQ(missing, 0);
  EXPECT_NEAR(mean, 1000, 1e-9);
  EXPECT_NEAR(sigma, 0, 1e-9);
}

TEST_F(SensorTest, NoiseMeanAndSigmaOnAPlane) {
  const SensorNoise noise{.enabled = true,
                          .sigma_per_m = 0.005,
                          .quantisation_m = 0,
                          .grazing_max_deg = 89,
                          .dropout = 0,
                          .seed = 7};
  const cv::Mat mm = RenderSensorView(*scene_, Narrow(), Above(), noise, 2);
  double mean, sigma, missing;
  Stats(mm, &mean, &sigma, &missing);
  EXPECT_EQ(missing, 0);
  // sigma = 0.005 * 1 m = 5 mm; 40000 samples: standard error of the mean 0.025 mm.
  EXPECT_NEAR(mean, 1000.0, 0.15);
  EXPECT_NEAR(sigma, std::sqrt(25.0 + 1.0 / 12), 0.15);  // plus millimetre rounding
  // sigma grows linearly with depth: the same sensor 2 m away.
  Eigen::Isometry3d far = Above();
  far.translation().z() = 2.0;
  Stats(RenderSensorView(*scene_, Narrow(), far, noise, 2), &mean, &sigma, &missing);
  EXPECT_NEAR(mean, 2000.0, 0.3);
  EXPECT_NEAR(sigma, 10.0, 0.25);
}

TEST_F(SensorTest, DropoutShareAndQuantisation) {
  const SensorNoise noise{.enabled = true,
                          .sigma_per_m = 0.002,
                          .quantisation_m = 0.01,
                          .grazing_max_deg = 85,
                          .dropout = 0.2,
                          .seed = 3};
  const cv::Mat mm = RenderSensorView(*scene_, Narrow(), Above(), noise, 1);
  double mean, sigma, missing;
  Stats(mm, &mean, &sigma, &missing);
  EXPECT_NEAR(missing, 0.2, 0.01);
  for (int v = 0; v < mm.rows; ++v)
    for (int u = 0; u < mm.cols; ++u) EXPECT_EQ(mm.at<std::uint16_t>(v, u) % 10, 0);
}

TEST_F(SensorTest, GrazingPixelsGoMissing) {
  SensorNoise noise{.enabled = true, .sigma_per_m = 0, .dropout = 0};
  noise.grazing_max_deg = 78;
  double mean, sigma, missing;
  Stats(RenderSensorView(*scene_, Narrow(64), Tilted(80), noise), &mean, &sigma, &missing);
  EXPECT_EQ(missing, 1.0);
  Stats(RenderSensorView(*scene_, Narrow(64), Tilted(60), noise), &mean, &sigma, &missing);
  EXPECT_EQ(missing, 0.0);
  EXPECT_NEAR(mean, 1000, 2);
  noise.enabled = false;  // an ideal sensor sees the grazing plate
  Stats(RenderSensorView(*scene_, Narrow(64), Tilted(80), noise), &mean, &sigma, &missing);
  EXPECT_EQ(missing, 0.0);
}

TEST_F(SensorTest, DeterministicForASeedAndIndependentOfJobs) {
  const SensorNoise noise{.enabled = true, .seed = 42};
  const cv::Mat a = RenderSensorView(*scene_, Narrow(96), Tilted(30), noise, 1);
  const cv::Mat b = RenderSensorView(*scene_, Narrow(96), Tilted(30), noise, 2);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  SensorNoise other = noise;
  other.seed = 43;
  EXPECT_GT(cv::norm(a, RenderSensorView(*scene_, Narrow(96), Tilted(30), other, 2), cv::NORM_INF),
            0);
}

TEST(SensorNoise, BadFieldsNamed) {
  auto expect_named = [](const SensorNoise& n, const std::string& field) {
    try {
      n.Validate();
      FAIL() << field;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(field + " ="), std::string::npos) << e.what();
    }
  };
  expect_named({.sigma_per_m = -1}, "sigma_per_m");
  expect_named({.quantisation_m = std::nan("")}, "quantisation_m");
  expect_named({.grazing_max_deg = 0}, "grazing_max_deg");
  expect_named({.grazing_max_deg = 95}, "grazing_max_deg");
  expect_named({.dropout = 1.5}, "dropout");
}

TEST_F(SensorTest, PngRoundTripInMillimetres) {
  const cv::Mat mm = RenderSensorView(*scene_, Narrow(64), Tilted(30), {.enabled = true}, 2);
  const auto dir = testing::ScratchDir("png");
  WriteDepthPng(dir / "depth.png", mm);
  const cv::Mat back = ReadDepthPng(dir / "depth.png");
  ASSERT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(back, mm, cv::NORM_INF), 0);
  // What any RGB-D tool sees: a 16-bit grayscale PNG of millimetres.
  const cv::Mat plain = cv::imread((dir / "depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(plain.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(plain, mm, cv::NORM_INF), 0);
  const DepthImage metres = DepthImageFromMillimetres(back);
  EXPECT_NEAR(metres.at(32, 32), back.at<std::uint16_t>(32, 32) * 0.001, 1e-6);
}

void ExpectPngError(const std::filesystem::path& path, ErrorKind kind, const std::string& what) {
  try {
    ReadDepthPng(path);
    FAIL() << "accepted " << path;
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

std::vector<char> ReadBytes(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void WriteBytes(const std::filesystem::path& p, const std::vector<char>& bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST_F(SensorTest, BadPngFilesRejectedNamingTheFile) {
  const auto dir = testing::ScratchDir("bad");
  ExpectPngError(dir / "missing.png", ErrorKind::kIo, "no such file");

  WriteBytes(dir / "garbage.png", {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'});
  ExpectPngError(dir / "garbage.png", ErrorKind::kInvalidInput, "not a PNG");
  WriteBytes(dir / "empty.png", {});
  ExpectPngError(dir / "empty.png", ErrorKind::kInvalidInput, "not a PNG");

  const cv::Mat mm = RenderSensorView(*scene_, Narrow(128), Tilted(30), {.enabled = true}, 2);
  WriteDepthPng(dir / "good.png", mm);
  const std::vector<char> good = ReadBytes(dir / "good.png");
  ASSERT_GT(good.size(), 200u);
  // Cut inside the image data, and cut only the final IEND chunk (which a decoder may not
  // miss, as the pixels are all there).
  for (std::size_t keep : {good.size() / 2, good.size() - 12, good.size() - 1, std::size_t{40}}) {
    WriteBytes(dir / "truncated.png", std::vector<char>(good.begin(), good.begin() + keep));
    SCOPED_TRACE("kept " + std::to_string(keep) + " of " + std::to_string(good.size()));
    ExpectPngError(dir / "truncated.png", ErrorKind::kInvalidInput, "truncated");
  }
  std::vector<char> flipped = good;
  flipped[good.size() / 2] ^= 0x5A;
  WriteBytes(dir / "corrupt.png", flipped);
  ExpectPngError(dir / "corrupt.png", ErrorKind::kInvalidInput, "CRC");

  cv::Mat eight(10, 10, CV_8UC1, cv::Scalar(7));
  ASSERT_TRUE(cv::imwrite((dir / "eight.png").string(), eight));
  ExpectPngError(dir / "eight.png", ErrorKind::kInvalidInput, "8-bit");
  cv::Mat colour(10, 10, CV_16UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(cv::imwrite((dir / "colour.png").string(), colour));
  ExpectPngError(dir / "colour.png", ErrorKind::kInvalidInput, "colour type");
  std::filesystem::create_directories(dir / "a-directory.png");
  ExpectPngError(dir / "a-directory.png", ErrorKind::kIo, "not a regular file");
}

TEST(DepthPng, WriteRejectsWrongTypeAndUnwritablePath) {
  const auto dir = testing::ScratchDir("write");
  EXPECT_THROW(WriteDepthPng(dir / "x.png", cv::Mat(4, 4, CV_8UC1, cv::Scalar(1))), Error);
  EXPECT_THROW(WriteDepthPng(dir / "x.png", cv::Mat()), Error);
  try {
    WriteDepthPng(dir / "no" / "such" / "dir.png", cv::Mat(4, 4, CV_16UC1, cv::Scalar(1)));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kIo);
    EXPECT_NE(std::string(e.what()).find("dir.png"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace capgrasp
