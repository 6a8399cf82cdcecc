#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "sensor_model/point_cloud_io.hpp"
#include "sensor_model/revolution.hpp"
#include "sensor_model/run_directory.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

using ::testing::HasSubstr;

const char* const kVlp16Capture =
    "pcap_hdl32e_vlp16/veloview_vlp-16-test-90deg-1-50-frames_VLP-16.pcap";

std::string export_to(const std::filesystem::path& dir, const std::string& format) {
  return "export '" + test::shared_data(kVlp16Capture).string() + "' --format " + format + " -o '" +
         dir.string() + "'";
}

TEST(ExportCommand, WritesOneFilePerRevolutionInEachFormat) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  // The revolutions as the library assembles them, to compare the files with.
  sensor::CaptureReader reader(test::shared_data(kVlp16Capture));
  std::vector<sensor::Revolution> revolutions;
  sensor::Revolution rev;
  while (reader.next(rev)) revolutions.push_back(rev);
  ASSERT_EQ(revolutions.size(), 50u);

  const auto dir = test::scratch_dir();
  for (const std::string format : {"ply", "pcd", "kitti", "csv"}) {
    const auto out = dir / format;
    const auto result = test::run_cli(export_to(out, format));
    ASSERT_EQ(result.exit_code, 0) << result.output;
    EXPECT_THAT(result.output, HasSubstr("wrote 50 " + format + " files (694358 points)"));
    std::size_t files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(out))
      files += entry.path().filename() != "manifest.json" ? 1 : 0;
    EXPECT_EQ(files, 50u) << format;
    sensor::verify_manifest(out);
  }
  const auto ply = sensor::read_ply(dir / "ply/000007.ply");
  ASSERT_EQ(ply.size(), revolutions[7].points.size());
  EXPECT_EQ(ply[100].x_m, revolutions[7].points[100].x_m);
  EXPECT_EQ(ply[100].ring, revolutions[7].points[100].ring);
  EXPECT_EQ(ply[100].stamp_s, revolutions[7].points[100].stamp_s);
  const auto pcd = sensor::read_pcd(dir / "pcd/000049.pcd");
  ASSERT_EQ(pcd.size(), revolutions[49].points.size());
  EXPECT_EQ(pcd.back().z_m, revolutions[49].points.back().z_m);
  EXPECT_NEAR(pcd.back().stamp_s, revolutions[49].points.back().stamp_s, 1e-6);
  const auto kitti = sensor::read_kitti_bin(dir / "kitti/000000.bin");
  ASSERT_EQ(kitti.size(), revolutions[0].points.size());
  EXPECT_NEAR(kitti[5].intensity, revolutions[0].points[5].intensity, 1e-3);
  const std::string csv = test::read_text(dir / "csv/000000.csv");
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')),
            revolutions[0].points.size() + 1);
}

TEST(ExportCommand, KeepPartialAddsTheFirstAndLastRevolutions) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir();
  const auto result = test::run_cli(export_to(dir, "kitti") + " --keep-partial");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "000051.bin"));
  EXPECT_FALSE(std::filesystem::exists(dir / "000052.bin"));
}

TEST(ExportCommand, RejectsBadOptions) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir();
  const auto bad_format = test::run_cli(export_to(dir, "las"));
  EXPECT_NE(bad_format.exit_code, 0);
  EXPECT_THAT(bad_format.output, HasSubstr("las"));
  const auto bad_cut = test::run_cli(export_to(dir, "ply") + " --cut-azimuth 400");
  EXPECT_NE(bad_cut.exit_code, 0);
  EXPECT_THAT(bad_cut.output, HasSubstr("cut_azimuth_deg: must be in [0, 360)"));
  EXPECT_TRUE(std::filesystem::is_empty(dir)) << "nothing written on a bad option";
  const auto help = test::run_cli("export --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.output, HasSubstr("--format"));
}

// The export folder is one transaction like a run directory: an existing one is refused unless
// --force replaces it as a whole; a cut capture is exported up to the cut with a warning, and
// --strict refuses it, writing nothing.
TEST(ExportCommand, TheFolderIsOneTransactionAndACutCaptureIsSaid) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir();
  const auto out = dir / "kitti";
  ASSERT_EQ(test::run_cli(export_to(out, "kitti")).exit_code, 0);
  std::ofstream(out / "999999.bin") << "from an older export";
  const auto refused = test::run_cli(export_to(out, "kitti"));
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_THAT(refused.output, HasSubstr("pass --force"));
  ASSERT_EQ(test::run_cli(export_to(out, "kitti") + " --force").exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(out / "999999.bin"));

  std::filesystem::copy_file(test::shared_data(kVlp16Capture), dir / "cut.pcap");
  std::filesystem::resize_file(dir / "cut.pcap",
                               std::filesystem::file_size(dir / "cut.pcap") - 700);
  const std::string cut = "export '" + (dir / "cut.pcap").string() + "' --format kitti -o '";
  const auto salvaged = test::run_cli(cut + (dir / "salvaged").string() + "'");
  EXPECT_EQ(salvaged.exit_code, 0) << salvaged.output;
  EXPECT_THAT(salvaged.output, HasSubstr("cut.pcap: cut inside the record at byte offset"));
  const auto strict = test::run_cli(cut + (dir / "strict").string() + "' --strict");
  EXPECT_EQ(strict.exit_code, 1) << strict.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "strict"));
}

}  // namespace
}  // namespace zenea
