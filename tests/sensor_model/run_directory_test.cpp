#include "sensor_model/run_directory.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

void write_run_file(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// Everything beside `directory` that belongs to it: its lock, staging and aside directories.
std::vector<std::string> companions(const fs::path& directory) {
  std::vector<std::string> names;
  const std::string prefix = "." + directory.filename().string() + ".";
  for (const auto& entry : fs::directory_iterator(directory.parent_path()))
    if (entry.path().filename().string().rfind(prefix, 0) == 0)
      names.push_back(entry.path().filename().string());
  return names;
}

std::string message_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(FileChecksum, IsXxh3Of64Bits) {
  const auto dir = test::scratch_dir();
  write_run_file(dir / "empty", "");
  EXPECT_EQ(checksum_hex(file_checksum(dir / "empty")), "2d06800538d394c2");  // XXH3-64 of ""
  EXPECT_THAT(message_of([&] { file_checksum(dir / "missing"); }), HasSubstr("missing"));
}

TEST(OutputDirectory, NothingAppearsUntilCommitAndThenEveryFileIsListed) {
  const auto out = test::scratch_dir() / "run";
  {
    OutputDirectory run(out, false);
    write_run_file(run.staging() / "a.txt", "alpha");
    write_run_file(run.staging() / "sub" / "b.bin", "beta!");
    EXPECT_FALSE(fs::exists(out));
    const auto files = run.commit({{"tool", "test"}});
    ASSERT_EQ(files.size(), 2u);
    EXPECT_EQ(files[0].name, "a.txt");
    EXPECT_EQ(files[1].name, "sub/b.bin");
    EXPECT_EQ(files[1].bytes, 5u);
  }
  EXPECT_EQ(test::read_text(out / "a.txt"), "alpha");
  const auto manifest = verify_manifest(out);
  EXPECT_EQ(manifest["tool"], "test");
  ASSERT_EQ(manifest["files"].size(), 2u);
  EXPECT_EQ(manifest["files"][0]["xxh3_64"], checksum_hex(file_checksum(out / "a.txt")));
  EXPECT_EQ(companions(out), std::vector<std::string>{".run.lock"});  // no staging left
}

TEST(OutputDirectory, AnUncommittedRunLeavesNothing) {
  const auto out = test::scratch_dir() / "run";
  {
    OutputDirectory run(out, false);
    write_run_file(run.staging() / "capture.pcap", "half");
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(companions(out), std::vector<std::string>{".run.lock"});
}

TEST(OutputDirectory, AnEarlierRunIsRefusedUnlessReplacedAsAWhole) {
  const auto out = test::scratch_dir() / "run";
  {
    OutputDirectory run(out, false);
    write_run_file(run.staging() / "old_only.txt", "old");
    write_run_file(run.staging() / "shared.txt", "old");
    run.commit({});
  }
  EXPECT_THAT(message_of([&] { OutputDirectory again(out, false); }), HasSubstr("--force"));
  {
    OutputDirectory run(out, true);
    write_run_file(run.staging() / "shared.txt", "new");
    EXPECT_EQ(test::read_text(out / "shared.txt"), "old");  // untouched until the commit
    run.commit({});
  }
  EXPECT_FALSE(fs::exists(out / "old_only.txt"));  // nothing of the older run adopted
  EXPECT_EQ(test::read_text(out / "shared.txt"), "new");
  EXPECT_EQ(verify_manifest(out)["files"].size(), 1u);
  EXPECT_EQ(companions(out), std::vector<std::string>{".run.lock"});
}

TEST(OutputDirectory, AnEmptyDirectoryIsUsedButAForeignOneIsNeverReplaced) {
  const auto dir = test::scratch_dir();
  fs::create_directories(dir / "empty");
  {
    OutputDirectory run(dir / "empty", false);
    write_run_file(run.staging() / "x", "x");
    run.commit({});
  }
  EXPECT_TRUE(fs::is_regular_file(dir / "empty" / "x"));
  write_run_file(dir / "mine" / "thesis.tex", "years of work");
  EXPECT_THAT(message_of([&] { OutputDirectory run(dir / "mine", true); }),
              HasSubstr("not a directory zenea wrote"));
  EXPECT_TRUE(fs::is_regular_file(dir / "mine" / "thesis.tex"));
}

TEST(OutputDirectory, OneWriterAtATimeAndNoWriterWhileReading) {
  const auto out = test::scratch_dir() / "run";
  {
    OutputDirectory first(out, false);
    EXPECT_THAT(message_of([&] { OutputDirectory second(out, false); }),
                HasSubstr("another zenea process (pid " + std::to_string(::getpid()) + ")"));
    EXPECT_THAT(message_of([&] { DirectoryReadLock reader(out); }), HasSubstr("writing"));
    first.commit({});
  }
  {
    const DirectoryReadLock reader(out);
    const DirectoryReadLock another_reader(out);
    EXPECT_THAT(message_of([&] { OutputDirectory writer(out, true); }),
                HasSubstr("another zenea process"));
  }
  OutputDirectory writer(out, true);  // free again
}

TEST(OutputDirectory, TheNextRunRemovesAndReportsWhatAKilledRunLeft) {
  const auto out = test::scratch_dir() / "run";
  write_run_file(out.parent_path() / ".run.staging-4242" / "capture.pcap", "12345678");
  OutputDirectory run(out, false);
  ASSERT_EQ(run.notices().size(), 1u);
  EXPECT_THAT(run.notices()[0], HasSubstr(".run.staging-4242 (8 bytes)"));
  EXPECT_THAT(run.notices()[0], HasSubstr("interrupted run"));
  EXPECT_FALSE(fs::exists(out.parent_path() / ".run.staging-4242"));
}

TEST(VerifyManifest, NamesTheFileThatDiffers) {
  const auto out = test::scratch_dir() / "run";
  {
    OutputDirectory run(out, false);
    write_run_file(run.staging() / "capture.pcap", "0123456789");
    write_run_file(run.staging() / "trajectory.txt", "poses");
    run.commit({});
  }
  verify_manifest(out);
  verify_listed_file(out / "capture.pcap");
  write_run_file(out / "capture.pcap", "0123456780");  // one byte changed
  EXPECT_THAT(message_of([&] { verify_manifest(out); }),
              AllOf(HasSubstr("capture.pcap"), HasSubstr("checksum")));
  EXPECT_THAT(message_of([&] { verify_listed_file(out / "capture.pcap"); }),
              HasSubstr("capture.pcap: checksum"));
  write_run_file(out / "capture.pcap", "01234");  // cut
  EXPECT_THAT(message_of([&] { verify_manifest(out); }), HasSubstr("capture.pcap: 5 bytes"));
  fs::remove(out / "capture.pcap");
  EXPECT_THAT(message_of([&] { verify_manifest(out); }), HasSubstr("capture.pcap: missing"));
  fs::remove(out / "manifest.json");
  EXPECT_THAT(message_of([&] { verify_manifest(out); }), HasSubstr("manifest.json: missing"));
  verify_listed_file(out / "trajectory.txt");  // no manifest: nothing to check against
}

TEST(RemoveListedFiles, TheManifestListsWhatIsLeftAndNamesWhatWasRemoved) {
  const auto out = test::scratch_dir() / "run";
  {
    OutputDirectory run(out, false);
    write_run_file(run.staging() / "capture.pcap", "0123456789");
    write_run_file(run.staging() / "trajectory.txt", "poses");
    run.commit({{"tool", "test"}});
  }
  const auto removed =
      remove_listed_files(out, [](const std::string& name) { return name == "capture.pcap"; });
  EXPECT_EQ(removed, std::vector<std::string>{"capture.pcap"});
  EXPECT_FALSE(fs::exists(out / "capture.pcap"));
  const auto manifest = verify_manifest(out);
  EXPECT_EQ(manifest["tool"], "test");
  ASSERT_EQ(manifest["files"].size(), 1u);
  EXPECT_EQ(manifest["files"][0]["name"], "trajectory.txt");
  ASSERT_EQ(manifest["removed"].size(), 1u);
  EXPECT_EQ(manifest["removed"][0]["name"], "capture.pcap");
  EXPECT_EQ(manifest["removed"][0]["bytes"], 10u);
  write_run_file(out / "trajectory.txt", "poseS");  // changed since: refused, nothing removed
  EXPECT_THAT(
      message_of([&] { remove_listed_files(out, [](const std::string&) { return true; }); }),
      HasSubstr("trajectory.txt: checksum"));
  EXPECT_TRUE(fs::exists(out / "trajectory.txt"));
}

TEST(VerifyManifest, RefusesPathsOutsideTheDirectory) {
  const auto dir = test::scratch_dir();
  write_run_file(dir / "run" / "manifest.json",
                 R"({"files": [{"name": "../secret", "bytes": 1, "xxh3_64": "0"}]})");
  EXPECT_THAT(message_of([&] { verify_manifest(dir / "run"); }), HasSubstr("outside"));
}

TEST(RequireOutside, RefusesAnOutputThatHoldsItsInput) {
  const auto dir = test::scratch_dir();
  require_outside(dir / "out", dir / "kitti", "the input");
  require_outside(dir / "kitti" / "out", dir / "kitti" / "0.bin", "the input");
  EXPECT_THAT(message_of([&] { require_outside(dir / "kitti", dir / "kitti", "the input"); }),
              HasSubstr("holds the input"));
  EXPECT_THAT(message_of([&] { require_outside(dir, dir / "kitti/0.bin", "the scan"); }),
              HasSubstr("holds the scan"));
  EXPECT_THAT(message_of([&] { require_outside(dir / "kitti/", dir / "kitti/.", "x"); }),
              HasSubstr("holds x"));
}

}  // namespace
}  // namespace zenea::sensor
