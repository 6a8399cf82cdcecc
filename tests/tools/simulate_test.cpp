// `zenea simulate` writes its run directory as one transaction (docs/run-directories.md): these
// tests stop it by signals at chosen points, fill its disk, run two at once and re-run it into
// old directories, and check that the directory holds the older run or the newer, never a mix.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>

#include "sensor_model/calibration.hpp"
#include "sensor_model/point_conversion.hpp"
#include "sensor_model/run_directory.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

namespace fs = std::filesystem;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kScenario = test::source_dir("scenarios/plaza_loop.yaml").string();

// An earlier run's directory, as the transaction leaves one: files and their manifest.
void write_earlier_run(const fs::path& dir) {
  sensor::OutputDirectory run(dir, false);
  for (const char* name : {"capture.pcap", "trajectory_sensor.txt", "calibration.yaml"})
    std::ofstream(run.staging() / name) << "the earlier run's " << name;
  run.commit({{"scenario_file", "earlier.yaml"}});
}

void expect_earlier_run(const fs::path& dir) {
  EXPECT_EQ(test::read_text(dir / "trajectory_sensor.txt"),
            "the earlier run's trajectory_sensor.txt");
  EXPECT_EQ(sensor::verify_manifest(dir)["scenario_file"], "earlier.yaml");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 4);
}

// Whatever a run into `dir` leaves beside it besides its lock file (a staging directory), and
// any temporary file in `dir` itself (`capture.pcap.tmp-PID`, where runs wrote before staging).
std::vector<std::string> leftovers(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir.parent_path())) {
    const std::string name = entry.path().filename().string();
    if (name.find(".staging-") != std::string::npos) names.push_back(name);
  }
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename().string();
    if (name.find(".tmp-") != std::string::npos) names.push_back(name);
  }
  return names;
}

// True once a run into `dir` writes a capture of at least `bytes`: in its staging directory
// (or in `dir` itself, which the test then fails on).
bool capture_in_progress(const fs::path& dir, std::uintmax_t bytes) {
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir.parent_path(), error)) {
    if (entry.path().filename().string().find(".staging-") == std::string::npos &&
        entry.path() != dir)
      continue;
    for (const auto& file : fs::directory_iterator(entry.path(), error))
      if (file.path().filename().string().rfind("capture.pcap", 0) == 0 &&
          file.file_size(error) >= bytes)
        return true;
  }
  return false;
}

TEST(SimulateCommand, AnExistingRunDirectoryIsRefusedWithoutForce) {
  const auto dir = test::scratch_dir() / "run";
  write_earlier_run(dir);
  const auto result =
      test::run_cli("simulate '" + kScenario + "' -o '" + dir.string() + "' --duration 0.2");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_THAT(result.output, HasSubstr("--force"));
  expect_earlier_run(dir);
}

// Finding 4: a scenario that fails late (a 16-laser calibration for the HDL-64E simulator)
// must leave the earlier run as it was, not with its trajectory and calibration overwritten.
TEST(SimulateCommand, AFailingRunLeavesTheEarlierRunAsItWas) {
  const auto scratch = test::scratch_dir();
  const auto dir = scratch / "run";
  write_earlier_run(dir);
  sensor::write_ros_yaml(sensor::vlp16_calibration(), scratch / "vlp16.yaml");
  std::ofstream(scratch / "sixteen.yaml") << "sensor:\n  calibration: vlp16.yaml\n";
  const auto result = test::run_cli("simulate '" + (scratch / "sixteen.yaml").string() + "' -o '" +
                                    dir.string() + "' --duration 0.3 --force");
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_THAT(result.output, HasSubstr("16 lasers"));
  expect_earlier_run(dir);
  EXPECT_THAT(leftovers(dir), testing::IsEmpty());
}

// Finding 6: --force replaces the directory as a whole; nothing of the older run is adopted.
TEST(SimulateCommand, ForceReplacesTheDirectoryAsAWhole) {
  const auto dir = test::scratch_dir() / "run";
  write_earlier_run(dir);
  fs::create_directories(dir / "map-paper");
  std::ofstream(dir / "ground_truth.csv") << "stale";
  const auto result = test::run_cli("simulate '" + kScenario + "' -o '" + dir.string() +
                                    "' --duration 0.2 --force");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_FALSE(fs::exists(dir / "map-paper"));
  EXPECT_FALSE(fs::exists(dir / "ground_truth.csv"));
  const auto manifest = sensor::verify_manifest(dir);
  EXPECT_THAT(manifest["files"].dump(), Not(HasSubstr("ground_truth.csv")));
  EXPECT_THAT(manifest["files"].dump(), HasSubstr("capture.pcap"));
  EXPECT_THAT(leftovers(dir), testing::IsEmpty());
}

// Finding 5: a second simulate into a directory being written is refused at once (the same
// command twice, as a user would start it: both exited 0 and left a mix).
TEST(SimulateCommand, ASecondRunIntoTheSameDirectoryIsRefused) {
  const auto dir = test::scratch_dir() / "run";
  // Long enough (about 3 s) that the first still holds the lock when the second, started on a
  // loaded machine, reaches it: 1.5 s of drive (0.8 s) let the first finish first under load.
  test::CliProcess first({"simulate", kScenario, "-o", dir.string(), "--duration", "8"});
  ASSERT_TRUE(test::eventually([&] { return !leftovers(dir).empty() || fs::exists(dir); }))
      << first.output();
  const auto second =
      test::run_cli("simulate '" + kScenario + "' -o '" + dir.string() + "' --duration 0.2");
  EXPECT_EQ(second.exit_code, 1) << second.output;
  EXPECT_THAT(second.output,
              HasSubstr("another zenea process (pid " + std::to_string(first.pid()) + ")"));
  EXPECT_EQ(first.wait(), 0) << first.output();
  EXPECT_DOUBLE_EQ(sensor::verify_manifest(dir)["config"]["run"]["duration_s"].get<double>(), 8.0);
}

// Finding 7: SIGINT or SIGTERM in the middle of the ray casting stops the run, exit 130, with
// no temporary left: nothing written into a new directory, an earlier run untouched.
TEST(SimulateCommand, SigintAndSigtermStopTheRunAndRemoveItsTemporaries) {
  for (const int signal : {SIGINT, SIGTERM}) {
    const auto fresh = test::scratch_dir() / "fresh";
    test::CliProcess into_fresh({"simulate", kScenario, "-o", fresh.string(), "--duration", "4"});
    ASSERT_TRUE(test::eventually([&] { return capture_in_progress(fresh, 100000); }))
        << into_fresh.output();
    into_fresh.send(signal);
    EXPECT_EQ(into_fresh.wait(), 130) << into_fresh.output();
    EXPECT_THAT(leftovers(fresh), testing::IsEmpty());
    EXPECT_FALSE(fs::exists(fresh));
  }
  for (const int signal : {SIGINT, SIGTERM}) {
    const auto dir = test::scratch_dir() / "run";
    write_earlier_run(dir);
    test::CliProcess run({"simulate", kScenario, "-o", dir.string(), "--duration", "4", "--force"});
    ASSERT_TRUE(test::eventually([&] { return capture_in_progress(dir, 100000); })) << run.output();
    run.send(signal);
    EXPECT_EQ(run.wait(), 130) << run.output();
    EXPECT_THAT(run.output(), HasSubstr(signal == SIGINT ? "SIGINT" : "SIGTERM"));
    expect_earlier_run(dir);
    EXPECT_THAT(leftovers(dir), testing::IsEmpty());
  }
}

// A killed run cannot clean up: the next run into the directory removes what it left, and says.
TEST(SimulateCommand, TheNextRunRemovesWhatAKilledRunLeft) {
  const auto dir = test::scratch_dir() / "run";
  write_earlier_run(dir);
  test::CliProcess killed(
      {"simulate", kScenario, "-o", dir.string(), "--duration", "4", "--force"});
  ASSERT_TRUE(test::eventually([&] { return capture_in_progress(dir, 100000); }))
      << killed.output();
  killed.send(SIGKILL);
  EXPECT_EQ(killed.wait(), 128 + SIGKILL);
  expect_earlier_run(dir);
  ASSERT_EQ(leftovers(dir).size(), 1u);
  const auto next = test::run_cli("simulate '" + kScenario + "' -o '" + dir.string() +
                                  "' --duration 0.2 --force");
  ASSERT_EQ(next.exit_code, 0) << next.output;
  EXPECT_THAT(next.output, HasSubstr("left by an interrupted run"));
  EXPECT_THAT(leftovers(dir), testing::IsEmpty());
  sensor::verify_manifest(dir);
}

// Finding 4: a write that fails (RLIMIT_FSIZE: EFBIG, as ENOSPC on a full disk) leaves the
// earlier run as it was. Without --force the run is refused before it writes (it overwrote the
// trajectories and vehicle_state.csv, then failed); with it, the failure names the file.
TEST(SimulateCommand, AFailedWriteLeavesTheEarlierRunAsItWas) {
  for (const bool force : {false, true}) {
    const auto dir = test::scratch_dir() / "run";
    write_earlier_run(dir);
    std::vector<std::string> arguments{"simulate",   kScenario,    "-o",
                                       dir.string(), "--duration", "1"};
    if (force) arguments.emplace_back("--force");
    test::CliProcess run(arguments, {.file_size_bytes = 1 << 20});
    EXPECT_EQ(run.wait(), 1) << run.output();
    EXPECT_THAT(run.output(), ContainsRegex(force ? "(capture.pcap|ground_truth.bin).*write failed"
                                                  : "earlier run; pass --force"));
    expect_earlier_run(dir);
    EXPECT_THAT(leftovers(dir), testing::IsEmpty());
  }
}

// The same on a really full file system: a 16 MB tmpfs in a mount namespace of its own.
TEST(SimulateCommand, AFullDiskLeavesTheEarlierRunAsItWas) {
  const auto scratch = test::scratch_dir();
  if (std::system("unshare -m true 2>/dev/null") != 0)
    GTEST_SKIP() << "no mount namespace here (unshare -m): the full-disk test needs one";
  const std::string mount = (scratch / "disk").string();
  fs::create_directories(mount);
  const std::string cli = ZENEA_CLI;
  const std::string script =
      "mount -t tmpfs -o size=16m none '" + mount +
      "' || exit 77\n"
      "'" +
      cli + "' simulate '" + kScenario + "' -o '" + mount + "/run' --duration 0.1 " +
      "--threads 1 >/dev/null 2>&1 || exit 10\n"
      "cp '" +
      mount + "/run/trajectory_sensor.txt' '" + scratch.string() +
      "/before.txt'\n"
      "'" +
      cli + "' simulate '" + kScenario + "' -o '" + mount + "/run' --duration 3 --force " + "> '" +
      scratch.string() +
      "/full.log' 2>&1\n"
      "echo $? > '" +
      scratch.string() +
      "/status'\n"
      "cmp '" +
      mount + "/run/trajectory_sensor.txt' '" + scratch.string() + "/before.txt' " +
      "|| exit 11\n"
      "ls -a '" +
      mount + "' > '" + scratch.string() + "/listing'\n";
  std::ofstream(scratch / "full_disk.sh") << script;
  const int status =
      std::system(("unshare -m sh '" + (scratch / "full_disk.sh").string() + "'").c_str());
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "mounting a tmpfs is not allowed here";
  ASSERT_EQ(WEXITSTATUS(status), 0) << test::read_text(scratch / "full.log");
  EXPECT_EQ(test::read_text(scratch / "status"), "1\n") << test::read_text(scratch / "full.log");
  EXPECT_THAT(test::read_text(scratch / "full.log"), HasSubstr("write failed"));
  EXPECT_THAT(test::read_text(scratch / "listing"), Not(HasSubstr("staging")));
}

// Finding 1: `--laps 0` without another limit would drive forever; it is refused at once
// (exit 2) and nothing is written.
TEST(SimulateCommand, LapsZeroWithoutAnotherLimitIsRefused) {
  const auto dir = test::scratch_dir() / "run";
  const auto result =
      test::run_cli("simulate '" + kScenario + "' -o '" + dir.string() + "' --laps 0");
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_THAT(result.output, HasSubstr("run.laps: 0 drives a closed route"));
  EXPECT_FALSE(fs::exists(dir));
}
}  // namespace
}  // namespace zenea
