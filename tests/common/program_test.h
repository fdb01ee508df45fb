#pragma once
// Running the ferroclimb program as a user does, from tests: exit code, stdout, stderr, in a fresh
// temporary folder per test, with checks for the bad-input contract (exit 2, one line naming the
// file) and for leftovers.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace ferroclimb::test {

namespace fs = std::filesystem;

inline const std::string kProgram = FERROCLIMB_PROGRAM;
inline const std::string kSource = FERROCLIMB_SOURCE_DIR;

struct Result {
  int exit_code = -1;
  std::string out;
  std::string err;
};

/// Runs the built ferroclimb program in a fresh temporary folder per test.
class ProgramTest : public testing::Test {
 protected:
  void SetUp() override {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    // Suite and test name: tests of different suites may share a name and run in parallel under
    // ctest -j.
    dir_ = fs::path(testing::TempDir()) /
           (std::string("ferroclimb_cli_") + info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  Result run(const std::string& args) const {
    const std::string err_file = path("stderr.txt");
    const std::string command = kProgram + " " + args + " 2>" + err_file;
    Result result;
    FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) return result;
    char buffer[4096];
    for (size_t n; (n = fread(buffer, 1, sizeof buffer, pipe)) > 0;) result.out.append(buffer, n);
    const int status = pclose(pipe);
    result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    result.err = read(err_file);
    fs::remove(err_file);
    return result;
  }

  static std::string read(const std::string& file) {
    std::ifstream in(file, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  static void write(const std::string& file, const std::string& text) {
    std::ofstream(file) << text;
  }

  /// Width and height from a PNG's header, or {0, 0} if it is not a PNG.
  static std::pair<int, int> pngSize(const std::string& file) {
    const std::string bytes = read(file);
    if (bytes.size() < 24 || bytes.compare(1, 3, "PNG") != 0) return {0, 0};
    auto be32 = [&](size_t at) {
      return (uint8_t(bytes[at]) << 24) | (uint8_t(bytes[at + 1]) << 16) |
             (uint8_t(bytes[at + 2]) << 8) | uint8_t(bytes[at + 3]);
    };
    return {static_cast<int>(be32(16)), static_cast<int>(be32(20))};
  }

  /// Bad input: exit 2 and exactly one line on stderr that names `file`.
  void expectBadInput(const std::string& args, const std::string& file) const {
    const Result r = run(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(file), std::string::npos) << args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
  }

  /// Nothing named NAME or NAME.* in the temporary folder.
  void expectNothingNamed(const std::string& name) const {
    for (const auto& entry : fs::directory_iterator(dir_)) {
      EXPECT_NE(entry.path().filename().string().rfind(name, 0), 0u)
          << "left behind: " << entry.path();
    }
  }

  fs::path dir_;
};

}  // namespace ferroclimb::test
