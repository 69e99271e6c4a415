#include "leaf_probe/perception/cloud_io.h"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "../support/synthetic_plant.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;

class CloudIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("leaf_probe_cloud_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    for (int i = 0; i < 50; ++i) cloud_.push_back(pcl::PointXYZ(0.001f * i, -0.002f * i, 0.3f + 0.0001f * i));
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void expectSameCloud(const pcl::PointCloud<pcl::PointXYZ>& other) const {
    ASSERT_EQ(other.size(), cloud_.size());
    for (size_t i = 0; i < cloud_.size(); ++i) {
      EXPECT_NEAR(other[i].x, cloud_[i].x, 1e-6);
      EXPECT_NEAR(other[i].y, cloud_[i].y, 1e-6);
      EXPECT_NEAR(other[i].z, cloud_[i].z, 1e-6);
    }
  }
  fs::path dir_;
  pcl::PointCloud<pcl::PointXYZ> cloud_;
};

TEST_F(CloudIo, ReadsPcdPlyAndXyzText) {
  ASSERT_EQ(pcl::io::savePCDFileBinary(path("a.pcd"), cloud_), 0);
  ASSERT_EQ(pcl::io::savePLYFileASCII(path("a.ply"), cloud_), 0);
  {
    std::ofstream xyz(path("a.xyz"));
    xyz << "# x y z intensity\n\n";
    for (const auto& p : cloud_) xyz << p.x << " " << p.y << "\t" << p.z << " 17 extra\n";
  }
  for (const char* name : {"a.pcd", "a.ply", "a.xyz"}) {
    auto loaded = loadCloud(path(name));
    ASSERT_TRUE(loaded.ok()) << name << ": " << loaded.error();
    expectSameCloud(**loaded);
  }
}

TEST_F(CloudIo, BadFilesAreErrors) {
  EXPECT_FALSE(loadCloud(path("missing.pcd")).ok());
  EXPECT_FALSE(loadCloud(path("missing.txt")).ok());
  {
    std::ofstream bad(path("bad.txt"));
    bad << "0.1 0.2 0.3\n0.1 oops\n";
  }
  auto result = loadCloud(path("bad.txt"));
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find(":2:"), std::string::npos) << result.error();
  {
    std::ofstream bad(path("bad.pcd"));
    bad << "not a pcd file\n";
  }
  EXPECT_FALSE(loadCloud(path("bad.pcd")).ok());
  {
    std::ofstream bad(path("bad.ply"));
    bad << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float intensity\nend_header\n1\n2\n";
  }
  result = loadCloud(path("bad.ply"));
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find("x/y/z"), std::string::npos) << result.error();
}

TEST_F(CloudIo, JsonAndTopView) {
  test::SyntheticPlantOptions options;
  options.spacing_m = 0.001;
  const test::SyntheticPlant plant = test::makeSyntheticPlant(options);
  LeafSegmenterConfig config;
  config.segment_box_min_m = {-10.0, -10.0, plant.pot_centre.z() + 0.01};
  auto result = LeafSegmenter(config).segment(plant.cloud);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_FALSE(result->candidates.empty());
  const std::string json = toJson(*result);
  for (const char* key : {"\"segments\"", "\"candidates\"", "\"timing_ms\"", "\"area_m2\"", "\"centroid\"",
                          "\"position\"", "\"normal\"", "\"rms_m\"", "\"segment\"", "\"empty_reason\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
  size_t count = 0;
  for (size_t at = json.find("\"rms_m\""); at != std::string::npos; at = json.find("\"rms_m\"", at + 1)) ++count;
  EXPECT_EQ(count, result->candidates.size());

  ASSERT_TRUE(writeTopViewPng(*result, path("top.png"), 0.0005).ok());
  const cv::Mat image = cv::imread(path("top.png"));
  ASSERT_FALSE(image.empty());
  EXPECT_GT(image.cols, 500);  // 0.34 m at 0.5 mm
  size_t white = 0, red = 0;
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) {
      const cv::Vec3b c = image.at<cv::Vec3b>(v, u);
      white += c == cv::Vec3b(255, 255, 255);
      red += c == cv::Vec3b(0, 0, 255);
    }
  }
  EXPECT_GT(white, result->candidates.size());
  EXPECT_GT(red, 1000u);  // the pot is rejected
  EXPECT_FALSE(writeTopViewPng(LeafSegmentation(), path("empty.png")).ok());
  EXPECT_FALSE(writeTopViewPng(*result, path("no_such_dir/top.png")).ok());
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

// Hostile and truncated headers: every one must give an error (not a crash, not an abort from a huge allocation).
TEST_F(CloudIo, HostileHeadersAreErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"neg.ply",
       "ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\nproperty float y\nproperty float z\n"
       "end_header\n1 2 3\n"},
      {"huge.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n0123456789ab"},
      {"huge_ascii.ply",
       "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n1 2 3\n"},
      {"overflow.ply",
       "ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n"},
      {"faces_first.ply",
       "ply\nformat binary_little_endian 1.0\nelement face 3000000000\n"
       "property list uchar int vertex_indices\nelement vertex 1\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n\x03"},
      {"list_len.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\n"
       "property float z\nend_header\n255 1 2\n"},
      {"no_end.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"},
      {"bad_type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n"},
      {"no_format.ply",
       "ply\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"},
      {"neg.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH -1\nHEIGHT 1\nPOINTS -1\n"
       "DATA ascii\n1 2 3\n"},
      {"huge.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4000000000\nHEIGHT 1\n"
       "POINTS 4000000000\nDATA binary\nabcdefghijkl"},
      {"mismatch.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\nHEIGHT 1\n"
       "POINTS 11\nDATA ascii\n1 2 3\n"},
      {"lists.pcd", "VERSION .7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n"},
      {"size.pcd", "VERSION .7\nFIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n"},
      {"count.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 4000000000\nWIDTH 1\nHEIGHT 1\n"
       "DATA binary\nabcdefghijkl"},
      {"compressed.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100\nHEIGHT 1\n"
       "DATA binary_compressed\n\xff\xff\xff\x7f\xb0\x04\x00\x00"},
      {"no_data.pcd", "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\n"},
      {"bad.xyz", "1 2 3\n4 5\n"},
  };
  for (const auto& [name, text] : cases) {
    {
      std::ofstream out(path(name), std::ios::binary);
      out << text;
    }
    auto loaded = loadCloud(path(name));
    EXPECT_FALSE(loaded.ok()) << name << " was accepted with " << (loaded.ok() ? (*loaded)->size() : 0) << " points";
    if (!loaded.ok()) {
      EXPECT_NE(loaded.error().find(path(name)), std::string::npos) << loaded.error();
    }
  }
}

// A huge file that is not what its name says (a 2 GB sparse file: no line breaks, no header) is refused from its
// first bytes, and the error quotes at most one short line of it; a valid header followed by 2 GB reads only what
// the header counts. (Before, such a file was read whole: 82-119 s, 10.5 GB, a 2 GB error message.)
TEST_F(CloudIo, HugeFilesAreJudgedByTheirHeaderNotReadWhole) {
  constexpr uintmax_t kHuge = 2ull << 30;
  for (const char* name : {"zeros.pcd", "zeros.ply", "zeros.xyz", "text.pcd"}) {
    {
      std::ofstream out(path(name), std::ios::binary);
      if (std::string(name) == "text.pcd") out << "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH ";
    }
    fs::resize_file(path(name), kHuge);  // sparse: no disk space, no time
    auto loaded = loadCloud(path(name));
    ASSERT_FALSE(loaded.ok()) << name;
    EXPECT_LT(loaded.error().size(), 400u) << name << ": " << loaded.error().substr(0, 400);
    EXPECT_NE(loaded.error().find(path(name)), std::string::npos) << loaded.error();
    fs::remove(path(name));
  }
  // A valid binary header for 50 points, then 2 GB of nothing: the 50 points, 600 bytes of data read.
  ASSERT_EQ(pcl::io::savePCDFileBinary(path("padded.pcd"), cloud_), 0);
  fs::resize_file(path("padded.pcd"), kHuge);
  auto padded = loadCloud(path("padded.pcd"));
  ASSERT_TRUE(padded.ok()) << padded.error();
  expectSameCloud(**padded);
  // A header that counts more points than the file's size holds is refused before its data is read.
  {
    std::ofstream out(path("short.pcd"), std::ios::binary);
    out << "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 200000000\nHEIGHT 1\nDATA binary\n";
  }
  fs::resize_file(path("short.pcd"), 1000000);
  auto short_file = loadCloud(path("short.pcd"));
  ASSERT_FALSE(short_file.ok());
  EXPECT_NE(short_file.error().find("the header says 200000000 points but the data holds at most"), std::string::npos)
      << short_file.error();
}

// Every truncation of valid files (ASCII, binary and compressed PCD, ASCII and binary PLY) is read or refused,
// never a crash; a truncation that is accepted still holds every point, and the complete file reads back exactly.
TEST_F(CloudIo, TruncatedFilesNeverCrash) {
  ASSERT_EQ(pcl::io::savePCDFileBinary(path("b.pcd"), cloud_), 0);
  ASSERT_EQ(pcl::io::savePCDFileASCII(path("a.pcd"), cloud_), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(path("c.pcd"), cloud_), 0);
  ASSERT_EQ(pcl::io::savePLYFileBinary(path("b.ply"), cloud_), 0);
  ASSERT_EQ(pcl::io::savePLYFileASCII(path("a.ply"), cloud_), 0);
  for (const char* name : {"b.pcd", "a.pcd", "c.pcd", "b.ply", "a.ply"}) {
    std::ifstream in(path(name), std::ios::binary);
    const std::string full((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto loaded = loadCloud(path(name));
    ASSERT_TRUE(loaded.ok()) << name << ": " << loaded.error();
    expectSameCloud(**loaded);
    const std::string ext = std::string(name).substr(2);
    size_t accepted = 0;
    const size_t step = std::max<size_t>(1, full.size() / 300);
    for (size_t cut = 0; cut + 1 < full.size(); cut += step) {
      const std::string cut_name = "cut" + std::to_string(cut) + "." + ext;
      {
        std::ofstream out(path(cut_name), std::ios::binary);
        out << full.substr(0, cut);
      }
      auto partial = loadCloud(path(cut_name));
      if (partial.ok()) {
        ++accepted;
        EXPECT_EQ((*partial)->size(), cloud_.size()) << name << " cut at " << cut << " read with missing points";
      }
    }
    // Binary PCD needs every byte (text may lose its last digits, PLY trailing elements after the vertices).
    if (ext == "pcd" && name[0] != 'a') {
      EXPECT_EQ(accepted, 0u) << name;
    }
  }
}

}  // namespace
}  // namespace leaf_probe
