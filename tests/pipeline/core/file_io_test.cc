// Checked file I/O (issue 13): every input is a regular file within a limit - a FIFO, a device,
// a folder, a symbolic-link loop or an over-long path is refused at once with the path and the
// reason - model files and records go through the same reader, output folders are checked
// before use, a full disk is an IoError with the errno, the output-folder lock, strict JSON,
// and PCD files written through the checked writer.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cstring>
#include <fstream>
#include <functional>
#include <pcl/io/pcd_io.h>

#include "pipeline/core/check.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/folder_lock.h"
#include "pipeline/core/json_input.h"
#include "pipeline/core/pcd_file.h"
#include "pipeline/perception/gmm.h"
#include "pipeline/perception/histogram_detector.h"
#include "pipeline/results/results.h"
#include "tests/test_data.h"

namespace pb {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return std::string("InputError: ") + e.what();
  } catch (const IoError& e) {
    return std::string("IoError: ") + e.what();
  } catch (const std::exception& e) {
    return std::string("other: ") + e.what();
  }
  return "no error";
}

// Runs `f` in a forked child and returns its ErrorOf text, or "timed out" when it has not ended
// within `seconds` (the child is then killed by its pid): a call that blocks on a FIFO fails
// the test instead of hanging it.
std::string ErrorWithin(double seconds, const std::function<void()>& f) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    const std::string e = ErrorOf(f);
    if (write(fds[1], e.data(), e.size()) < 0) {}
    _exit(0);
  }
  close(fds[1]);
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(seconds)) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      close(fds[0]);
      return "timed out";
    }
    usleep(10000);
  }
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  return out;
}

bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(InputFiles, AFifoIsRefusedAtOnceByEveryReader) {
  const auto dir = testing::ScratchDir("input_fifo");
  const auto fifo = dir / "model.json";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0644), 0);
  // Before: std::ifstream waited for a writer for ever.
  for (const auto& [what, f] : std::vector<std::pair<std::string, std::function<void()>>>{
           {"gmm", [&] { GmmModelSet::Load(fifo); }},
           {"histogram", [&] { HistogramDetectorModel::Load(fifo); }},
           {"records", [&] { ReadTrialsJsonl(fifo, true); }},
           {"any", [&] { ReadInputFile(fifo, "scenario file"); }}}) {
    const std::string e = ErrorWithin(10, f);
    EXPECT_TRUE(Has(e, "InputError: " + fifo.string()) && Has(e, "is a FIFO, expected a regular file")) << what << ": " << e;
  }
}

TEST(InputFiles, DevicesFoldersLoopsAndLongPathsAreBadInputNamingThePath) {
  const auto dir = testing::ScratchDir("input_kinds");
  std::filesystem::create_symlink(dir / "b", dir / "a");
  std::filesystem::create_symlink(dir / "a", dir / "b");
  std::filesystem::create_symlink("/dev/zero", dir / "zero.json");
  const std::string long_path = (dir / std::string(300, 'x')).string() + "/" + std::string(5000, 'y') + ".json";
  // Before: /dev/zero grew without end, a folder gave "not valid JSON", the others an ifstream
  // error without the reason.
  EXPECT_TRUE(Has(ErrorWithin(10, [&] { GmmModelSet::Load("/dev/zero"); }), "is a character device")) ;
  EXPECT_TRUE(Has(ErrorOf([&] { GmmModelSet::Load(dir / "zero.json"); }), "is a character device"));
  EXPECT_TRUE(Has(ErrorOf([&] { GmmModelSet::Load(dir); }), "InputError: " + dir.string() + ": gmm model file: is a folder"));
  EXPECT_TRUE(Has(ErrorOf([&] { HistogramDetectorModel::Load(dir); }), "is a folder"));
  EXPECT_TRUE(Has(ErrorOf([&] { ReadTrialsJsonl("/dev/zero", true); }), "InputError: /dev/zero: trial records: is a character device"));
  EXPECT_TRUE(Has(ErrorOf([&] { ReadInputFile(dir / "a", "mesh file"); }), "Too many levels of symbolic links"));
  EXPECT_TRUE(Has(ErrorOf([&] { ReadInputFile(long_path, "mesh file"); }), "File name too long"));
  EXPECT_EQ(InputFileProblem(dir / "a"), "cannot open: Too many levels of symbolic links");
  EXPECT_EQ(InputFileProblem(long_path), "cannot open: File name too long");
  EXPECT_EQ(InputFileProblem(dir / "none"), "no such file");
  EXPECT_EQ(InputFileProblem(dir), "is a folder, expected a regular file");
  EXPECT_EQ(InputFileProblem("/dev/null"), "is a character device, expected a regular file");
  std::ofstream(dir / "ok.txt") << "x";
  EXPECT_EQ(InputFileProblem(dir / "ok.txt"), "");
}

TEST(OutputFolders, NotAFolderOrTooLongIsBadInputAndAFailedCreateNamesTheErrno) {
  const auto dir = testing::ScratchDir("output_folders");
  std::ofstream(dir / "file") << "x";
  EXPECT_EQ(ErrorOf([&] { PrepareOutputFolder(dir / "file", "--out"); }),
            "InputError: --out " + (dir / "file").string() + ": is a regular file, expected a folder");
  EXPECT_EQ(ErrorOf([&] { PrepareOutputFolder("/dev/null", "--out"); }),
            "InputError: --out /dev/null: is a character device, expected a folder");
  EXPECT_EQ(ErrorOf([&] { PrepareOutputFolder("", "--out"); }), "InputError: --out: an empty folder name");
  EXPECT_TRUE(Has(ErrorOf([&] { PrepareOutputFolder(std::string(PATH_MAX + 10, 'a'), "--out"); }),
                  "more than the system's limit of"));
  EXPECT_TRUE(Has(ErrorOf([&] { PrepareOutputFolder(dir / std::string(NAME_MAX + 1, 'n'), "--out"); }),
                  "a folder name of 256 characters"));
  // No folder can be made under /proc: a run-time failure naming the path and the errno.
  const std::string e = ErrorOf([&] { PrepareOutputFolder("/proc/pickbench_no/out", "--out"); });
  EXPECT_TRUE(Has(e, "IoError: /proc/pickbench_no/out: cannot create the folder: ")) << e;
  PrepareOutputFolder(dir / "new" / "nested", "--out");
  EXPECT_TRUE(std::filesystem::is_directory(dir / "new" / "nested"));
}

TEST(OutputFiles, AFullDiskIsAnIoErrorWithTheErrno) {
  EXPECT_EQ(ErrorOf([] { WriteFile("/dev/full", "some bytes"); }),
            "IoError: /dev/full: cannot write: No space left on device");
  const auto dir = testing::ScratchDir("output_full");
  std::filesystem::create_symlink("/dev/full", dir / "summary.json.tmp");
  EXPECT_TRUE(Has(ErrorOf([&] { WriteFileAtomically(dir / "summary.json", "{}"); }), "No space left on device"));
  EXPECT_FALSE(std::filesystem::exists(dir / "summary.json"));
  EXPECT_FALSE(std::filesystem::is_symlink(dir / "summary.json.tmp"));  // the temporary is removed
}

TEST(FolderLock, ASecondHolderIsRefusedUntilTheFirstLetsGo) {
  const auto dir = testing::ScratchDir("folder_lock");
  {
    const FolderLock first(dir);
    const std::string e = ErrorOf([&] { FolderLock second(dir); });
    EXPECT_EQ(e, "InputError: " + dir.string() + " is in use by another pickbench process (pid " +
                     std::to_string(getpid()) + "): wait until it ends (then --resume continues it), or choose another --out");
  }
  EXPECT_EQ(ErrorOf([&] { FolderLock again(dir); }), "no error");
}

TEST(JsonInput, DuplicateKeysDeepNestingAndSyntaxErrorsAreBadInput) {
  EXPECT_EQ(ParseJsonInput(R"({"a": 1, "b": [1, {"c": null}]})", "f.json").at("b").at(1).count("c"), 1u);
  // Before: nlohmann kept the last of two keys silently.
  EXPECT_EQ(ErrorOf([] { ParseJsonInput(R"({"outcome": "error", "outcome": "success"})", "f.json"); }),
            "InputError: f.json: not valid JSON: duplicate key 'outcome'");
  EXPECT_EQ(ErrorOf([] { ParseJsonInput(std::string(100, '[') + std::string(100, ']'), "f.json"); }),
            "InputError: f.json: not valid JSON: nested more than 64 levels deep");
  EXPECT_TRUE(Has(ErrorOf([] { ParseJsonInput("{\n\"a\": 1,\n}", "f.json"); }), "InputError: f.json:3: not valid JSON: "));
  EXPECT_TRUE(Has(ErrorOf([] { ParseJsonInput("\"\xff\"", "f.json"); }), "InputError: f.json:1: not valid JSON"));
}

TEST(JsonlRecords, ADuplicateKeyInARecordNamesItsLine) {
  const std::string e = ErrorOf([] {
    ParseTrialsJsonl("{\"a\": 1}\n{\"trial\": 1, \"trial\": 2}\n", "trials.jsonl", true);
  });
  EXPECT_EQ(e, "InputError: trials.jsonl:2: not valid JSON: duplicate key 'trial'");
}

TEST(PcdFile, TheBytesArePclsAndAFullDiskIsAnIoError) {
  pcl::PointCloud<pcl::PointXYZRGB> cloud(7, 3);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    cloud[i].x = 0.1f * i, cloud[i].y = -0.2f * i, cloud[i].z = i % 3 ? 1.0f + i : std::nanf("");
    cloud[i].r = static_cast<std::uint8_t>(10 * i), cloud[i].g = 7, cloud[i].b = static_cast<std::uint8_t>(255 - i);
  }
  cloud.is_dense = false;
  cloud.sensor_origin_ = Eigen::Vector4f(0.5f, -0.25f, 1.0f, 0.0f);
  cloud.sensor_orientation_ = Eigen::Quaternionf(0.5f, 0.5f, -0.5f, 0.5f);
  const auto dir = testing::ScratchDir("pcd_file");
  ASSERT_EQ(pcl::io::savePCDFileBinary((dir / "pcl.pcd").string(), cloud), 0);
  WritePcdBinary(dir / "ours.pcd", cloud);
  EXPECT_EQ(ReadInputFile(dir / "ours.pcd", "pcd"), ReadInputFile(dir / "pcl.pcd", "pcd"));
  pcl::PointCloud<pcl::PointXYZRGB> back;
  ASSERT_EQ(pcl::io::loadPCDFile((dir / "ours.pcd").string(), back), 0);
  EXPECT_EQ(back.width, 7u);
  EXPECT_EQ(back[4].r, 40);
  // Before: PCL's mmap writer; on a full disk a SIGBUS or a success with a cut file.
  EXPECT_EQ(ErrorOf([&] { WritePcdBinary("/dev/full", cloud); }), "IoError: /dev/full: cannot write: No space left on device");
}

}  // namespace
}  // namespace pb
