// Bad inputs as a hostile new user makes them (issue 15): each case copies a good small simulated
// dataset, breaks one thing, runs the CLI and checks the outcome a user is promised — the exit
// status, a message naming the file and the frame or field, no `.partial` left behind, and the
// input exactly as it was. A hang would fail the case (every command runs under `timeout`).
#include <gtest/gtest.h>

#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sys/stat.h>

#include "test_util.hpp"

namespace fs = std::filesystem;
using lidvel::test::ReadText;
using lidvel::test::WriteText;

namespace {

// Small enough to simulate in about a second, with a camera and a moving car so that every
// method has work to do on every frame.
const char* kScenario =
    "name: bad_input\nseed: 5\nduration_s: 0.8\n"
    "camera: {width: 320, height: 120, fx: 200, fy: 200, cx: 160, cy: 60, noise_std: 2.0}\n"
    "objects:\n"
    "  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [18, 2, 0], yaw_deg: 180}, speed_mps: 6}\n";
constexpr int kFrames = 8;

struct Result {
  int code;
  std::string out, err;
  std::string all() const { return out + err; }
};

// A command that hangs is killed after this long and fails its case with code 137.
constexpr int kTimeout_s = 120;

Result Shell(const std::string& cmd, const fs::path& dir) {
  const fs::path out = dir / "stdout.log", err = dir / "stderr.log";
  const std::string line = "timeout -s KILL " + std::to_string(kTimeout_s) + " " + cmd + " > " + out.string() + " 2> " + err.string();
  const int rc = std::system(line.c_str());
  Result r{WIFEXITED(rc) ? WEXITSTATUS(rc) : 255, ReadText(out), ReadText(err)};
  fs::remove(out);
  fs::remove(err);
  return r;
}

std::string Bin() { return std::string(LIDVEL_BINARY) + " -q "; }

// Every file under `dir` with its bytes (a link: its target; a FIFO: its kind), to prove the
// input untouched. Never opens anything but regular files.
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  if (!fs::exists(fs::symlink_status(dir))) return m;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const fs::file_status st = it->symlink_status();
    const std::string rel = it->path().lexically_relative(dir).string();
    if (fs::is_symlink(st)) m[rel] = "link:" + fs::read_symlink(it->path()).string();
    else if (fs::is_regular_file(st)) m[rel] = ReadText(it->path());
    else if (fs::is_directory(st)) m[rel] = "dir";
    else m[rel] = "special";
  }
  return m;
}

bool AnyPartial(const fs::path& dir) {
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it)
    if (it->path().filename().string().ends_with(".partial")) return true;
  return false;
}

// The good dataset and a good lidar run of it, made once per build of the binary and shared by
// every case (each ctest process would otherwise simulate again): built under a private name and
// renamed into place, so two test processes racing both end with one complete copy.
const fs::path& Fixture() {
  static const fs::path dir = [] {
    const fs::path base = fs::path(LIDVEL_BINARY).parent_path() / "test_fixtures";
    const auto stamp = fs::last_write_time(LIDVEL_BINARY).time_since_epoch().count();
    const fs::path final_dir = base / ("bad_input_" + std::to_string(stamp));
    if (fs::exists(final_dir / "done")) return final_dir;
    const fs::path tmp = base / ("tmp_" + std::to_string(::getpid()));
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    WriteText(tmp / "s.yaml", kScenario);
    Result r = Shell(Bin() + "simulate " + (tmp / "s.yaml").string() + " -o " + (tmp / "ds").string(), tmp);
    EXPECT_EQ(r.code, 0) << r.all();
    r = Shell(Bin() + "run " + (tmp / "ds").string() + " -o " + (tmp / "run").string() + " --method lidar", tmp);
    EXPECT_EQ(r.code, 0) << r.all();
    WriteText(tmp / "done", "");
    std::error_code ec;
    fs::rename(tmp, final_dir, ec);
    if (ec) fs::remove_all(tmp);   // another process got there first
    return final_dir;
  }();
  return dir;
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("lidvel_bad_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::copy(Fixture() / "ds", ds(), fs::copy_options::recursive);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path ds() const { return dir_ / "ds"; }
  fs::path out() const { return dir_ / "out"; }
  fs::path frame_pcd(int k) const { return ds() / "lidar" / (Name(k) + ".pcd"); }
  fs::path frame_png(int k) const { return ds() / "camera" / (Name(k) + ".png"); }
  static std::string Name(int k) {
    char b[16];
    std::snprintf(b, sizeof b, "%06d", k);
    return b;
  }
  // Runs `args` with the dataset snapshotted before and after: the input must come back unchanged
  // and no staging directory may remain, whatever the outcome.
  Result Run(const std::string& args, const fs::path& cwd = {}) {
    const auto before = Snapshot(ds());
    const std::string cmd = cwd.empty() ? Bin() + args : "sh -c 'cd " + cwd.string() + " && " + Bin() + args + "'";
    Result r = Shell(cmd, dir_);
    EXPECT_EQ(Snapshot(ds()), before) << "the input dataset changed";
    EXPECT_FALSE(AnyPartial(dir_)) << "a .partial directory remains";
    return r;
  }
  Result RunDs(const std::string& extra = "") { return Run("run " + ds().string() + " -o " + out().string() + " " + extra); }
  void ExpectError(const Result& r, const std::vector<std::string>& names) {
    EXPECT_EQ(r.code, 1) << r.all();
    for (const std::string& n : names) EXPECT_NE(r.err.find(n), std::string::npos) << "expected '" << n << "' in: " << r.err;
    EXPECT_FALSE(fs::exists(out())) << "output written despite the error";
  }
  // The run finished, skipping `frame` and listing it with an error naming `names`.
  nlohmann::json ExpectSkipped(const Result& r, int frame, const std::vector<std::string>& names) {
    EXPECT_EQ(r.code, 0) << r.all();
    if (r.code != 0) return {};
    const nlohmann::json j = nlohmann::json::parse(ReadText(out() / "run.json"));
    EXPECT_EQ(j["frames"]["skipped"].get<int>(), 1);
    EXPECT_EQ(j["frames"]["processed"].get<int>(), kFrames - 1);
    bool listed = false;
    for (const auto& s : j["skipped"]) {
      if (s["frame"].get<int>() != frame) continue;
      listed = true;
      for (const std::string& n : names) EXPECT_NE(s["error"].get<std::string>().find(n), std::string::npos) << s["error"];
    }
    EXPECT_TRUE(listed) << j["skipped"];
    EXPECT_NE(r.err.find("skipping frame " + std::to_string(frame)), std::string::npos) << "warning not on stderr: " << r.err;
    EXPECT_EQ(r.out.find("skipping"), std::string::npos) << "warning on stdout";
    EXPECT_FALSE(fs::exists(out() / "clouds" / (Name(frame) + ".pcd")));
    return j;
  }
  // A bad camera image: the frame runs lidar-only, the image is counted under `counter` and
  // listed with its file in run.json, and a warning naming it goes to stderr.
  void ExpectImageReported(const Result& r, int frame, const std::string& counter, const std::string& text) {
    ASSERT_EQ(r.code, 0) << r.all();
    const nlohmann::json j = nlohmann::json::parse(ReadText(out() / "run.json"));
    EXPECT_EQ(j["frames"]["processed"].get<int>(), kFrames);
    EXPECT_EQ(j["camera"][counter].get<int>(), 1) << j["camera"];
    ASSERT_EQ(j["image_errors"].size(), 1u);
    EXPECT_EQ(j["image_errors"][0]["frame"].get<int>(), frame);
    const std::string e = j["image_errors"][0]["error"].get<std::string>();
    EXPECT_NE(e.find(Name(frame) + ".png"), std::string::npos) << e;
    EXPECT_NE(e.find(text), std::string::npos) << e;
    EXPECT_NE(r.err.find(Name(frame) + ".png"), std::string::npos) << r.err;
  }
  void SetDatasetMatrix(const std::string& key, const std::string& matrix) {
    std::string y = ReadText(ds() / "dataset.yaml");
    const size_t a = y.find(key + ": ["), b = y.find(']', a);
    ASSERT_NE(a, std::string::npos);
    y.replace(a, b - a + 1, key + ": " + matrix);
    WriteText(ds() / "dataset.yaml", y);
  }
  void SetFrameNumber(int row, const std::string& value) {
    std::string csv = ReadText(ds() / "frames.csv");
    size_t at = 0;
    for (int i = 0; i <= row; ++i) at = csv.find('\n', at) + 1;   // skip the header and `row` rows
    csv.replace(at, csv.find(',', at) - at, value);
    WriteText(ds() / "frames.csv", csv);
  }
  fs::path dir_;
};

std::string Header(const std::string& fields_line, const std::string& width, const std::string& height, const std::string& points,
                   const std::string& data = "binary") {
  return "# .PCD v0.7\nVERSION 0.7\n" + fields_line + "SIZE 4 4 4 4 4 1\nTYPE F F F F F U\nCOUNT 1 1 1 1 1 1\nWIDTH " + width +
         "\nHEIGHT " + height + "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + points + "\nDATA " + data + "\n";
}
const char* kFields = "FIELDS x y z intensity t line\n";

}  // namespace

// ---- Lidar frames: never a crash, whatever the bytes (PCL's reader crashed on these) ----

TEST_F(BadInput, ZeroBytePcdStrictIsAnError) {
  WriteText(frame_pcd(2), "");
  ExpectError(RunDs("--strict"), {"lidar/000002.pcd", "frame 2", "empty file"});
}

TEST_F(BadInput, ZeroBytePcdSkipsTheFrame) {
  WriteText(frame_pcd(2), "");
  ExpectSkipped(RunDs(), 2, {"000002.pcd", "empty file"});
}

TEST_F(BadInput, RandomBytesPcd) {
  std::string junk(4096, '\0');
  uint32_t x = 12345;
  for (char& c : junk) c = static_cast<char>((x = x * 1664525u + 1013904223u) >> 24);
  WriteText(frame_pcd(3), junk);
  ExpectSkipped(RunDs(), 3, {"000003.pcd"});
}

TEST_F(BadInput, PlainTextPcd) {
  WriteText(frame_pcd(1), "this is not a point cloud\njust some notes\n");
  ExpectError(RunDs("--strict"), {"000001.pcd", "frame 1", "not a PCD"});
}

TEST_F(BadInput, NulBytesPcd) {
  WriteText(frame_pcd(1), std::string(1000, '\0'));
  ExpectError(RunDs("--strict"), {"000001.pcd", "NUL"});
}

TEST_F(BadInput, PcdWithoutFieldsLine) {
  WriteText(frame_pcd(4), "VERSION 0.7\nSIZE 4\nTYPE F\nCOUNT 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1\n");
  ExpectError(RunDs("--strict"), {"000004.pcd", "FIELDS"});
}

TEST_F(BadInput, PcdWidthTimesHeightOverflows) {
  WriteText(frame_pcd(2), Header(kFields, "4294967296", "4294967296", "0") + std::string(64, 'x'));
  ExpectError(RunDs("--strict"), {"000002.pcd", "WIDTH"});
}

TEST_F(BadInput, PcdHugeWidthIsRefusedNotAllocated) {
  WriteText(frame_pcd(2), Header(kFields, "99999999", "1", "99999999") + std::string(64, 'x'));
  ExpectError(RunDs("--strict"), {"000002.pcd", "POINTS", "data bytes"});
}

TEST_F(BadInput, PcdPointsDiffersFromWidthTimesHeight) {
  WriteText(frame_pcd(2), Header(kFields, "2", "1", "3") + std::string(42, '\0'));
  ExpectError(RunDs("--strict"), {"000002.pcd", "POINTS", "WIDTH"});
}

TEST_F(BadInput, PcdPointsSmallerThanTheData) {
  // A header for 2 points over 3 points' bytes: the extra point is refused, not dropped.
  WriteText(frame_pcd(2), Header(kFields, "2", "1", "2") + std::string(63, '\x01'));
  ExpectError(RunDs("--strict"), {"000002.pcd", "POINTS", "holds 63"});
}

TEST_F(BadInput, PcdTruncatedData) {
  std::string pcd = ReadText(frame_pcd(5));
  WriteText(frame_pcd(5), pcd.substr(0, pcd.size() / 2));
  ExpectSkipped(RunDs(), 5, {"000005.pcd", "data bytes"});
}

TEST_F(BadInput, PcdUnknownType) {
  WriteText(frame_pcd(2), "FIELDS x\nSIZE 4\nTYPE Q\nWIDTH 1\nPOINTS 1\nDATA ascii\n1\n");
  ExpectError(RunDs("--strict"), {"000002.pcd", "TYPE"});
}

TEST_F(BadInput, PcdAsciiValueNotANumber) {
  WriteText(frame_pcd(2), Header(kFields, "1", "1", "1", "ascii") + "1 2 3 4 zero 0\n");
  ExpectError(RunDs("--strict"), {"000002.pcd", "point 0", "zero"});
}

TEST_F(BadInput, PcdMissingField) {
  WriteText(frame_pcd(2), "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  ExpectError(RunDs("--strict"), {"000002.pcd", "frame 2", "field 't'"});
}

TEST_F(BadInput, LidarPathIsADirectory) {
  fs::remove(frame_pcd(3));
  fs::create_directory(frame_pcd(3));
  ExpectError(RunDs("--strict"), {"000003.pcd", "frame 3", "is a directory"});
}

TEST_F(BadInput, LidarPathIsAFifo) {
  fs::remove(frame_pcd(3));
  ASSERT_EQ(::mkfifo(frame_pcd(3).c_str(), 0600), 0);
  ExpectSkipped(RunDs(), 3, {"000003.pcd", "not a regular file"});
}

TEST_F(BadInput, LidarSymlinkLoopSkipsTheFrame) {
  fs::remove(frame_pcd(6));
  fs::create_symlink("loop_b.pcd", frame_pcd(6));
  fs::create_symlink(frame_pcd(6).filename(), ds() / "lidar" / "loop_b.pcd");
  ExpectSkipped(RunDs(), 6, {"000006.pcd", "symbolic link loop"});
}

TEST_F(BadInput, LidarFileMissing) {
  fs::remove(frame_pcd(7));
  ExpectSkipped(RunDs(), 7, {"000007.pcd", "does not exist"});
}

TEST_F(BadInput, EvalOnZeroByteRunCloud) {
  fs::copy(Fixture() / "run", out(), fs::copy_options::recursive);
  WriteText(out() / "clouds" / "000002.pcd", "");
  const Result r = Run("eval " + ds().string() + " " + out().string());
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("clouds/000002.pcd"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out() / "metrics.json"));
}

// ---- Camera images: one bad image costs that frame's camera, counted and reported ----

TEST_F(BadInput, ImageSmallerThanTheCamera) {
  ASSERT_TRUE(cv::imwrite(frame_png(3).string(), cv::Mat(10, 10, CV_8UC3, cv::Scalar(128, 128, 128))));
  ExpectImageReported(RunDs("--method fusion"), 3, "image_wrong_size", "10×10");
}

TEST_F(BadInput, ImageLargerThanTheCamera) {
  ASSERT_TRUE(cv::imwrite(frame_png(3).string(), cv::Mat(240, 640, CV_8UC3, cv::Scalar(90, 90, 90))));
  ExpectImageReported(RunDs("--method fusion"), 3, "image_wrong_size", "640×240");
}

TEST_F(BadInput, PngHeaderClaiming60000SquaredPixels) {
  std::string png = ReadText(frame_png(4));
  const unsigned char dims[8] = {0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60};   // 60000 × 60000
  for (int i = 0; i < 8; ++i) png[16 + i] = static_cast<char>(dims[i]);
  WriteText(frame_png(4), png);
  ExpectImageReported(RunDs("--method fusion"), 4, "image_wrong_size", "60000×60000");
}

TEST_F(BadInput, CorruptImage) {
  WriteText(frame_png(2), "\x89PNG\r\n\x1a\n garbage");
  ExpectImageReported(RunDs("--method fusion"), 2, "image_unreadable", "not a readable image");
}

TEST_F(BadInput, ImagePathIsADirectory) {
  fs::remove(frame_png(5));
  fs::create_directory(frame_png(5));
  ExpectImageReported(RunDs("--method fusion"), 5, "image_unreadable", "is a directory");
}

TEST_F(BadInput, ImageSymlinkLoop) {
  fs::remove(frame_png(5));
  fs::create_symlink(frame_png(5).filename(), frame_png(5));
  ExpectImageReported(RunDs("--method fusion"), 5, "image_unreadable", "symbolic link loop");
}

// ---- Detection files: one bad number costs its frame ----

class BadDetections : public BadInput {
 protected:
  void SetUp() override {
    BadInput::SetUp();
    fs::create_directories(ds() / "detections");
    for (int k = 0; k < kFrames; ++k) WriteText(ds() / "detections" / (Name(k) + ".yaml"), "ob_num: 0\n");
  }
};

TEST_F(BadDetections, OneBadNumberSkipsThatFrame) {
  std::string pts = "[";
  for (int i = 0; i < 24; ++i) pts += (i ? ", " : "") + std::string(i == 7 ? "1.2.3" : "1");
  WriteText(ds() / "detections" / "000004.yaml", "ob_num: 1\nob1: {class: car, confidence: 0.9, points: " + pts + "]}\n");
  ExpectSkipped(RunDs("--detector file"), 4, {"000004.yaml", "ob1.points[7]"});
}

TEST_F(BadDetections, OneBadNumberStrictStops) {
  WriteText(ds() / "detections" / "000004.yaml", "ob_num: 1\nob1: {class: car, confidence: two, points: []}\n");
  ExpectError(RunDs("--detector file --strict"), {"000004.yaml", "frame 4", "ob1.confidence"});
}

TEST_F(BadDetections, DetectionFileIsAFifo) {
  fs::remove(ds() / "detections" / "000001.yaml");
  ASSERT_EQ(::mkfifo((ds() / "detections" / "000001.yaml").c_str(), 0600), 0);
  ExpectSkipped(RunDs("--detector file"), 1, {"000001.yaml", "not a regular file"});
}

// ---- dataset.yaml: mounts that are not rigid motions are errors, not re-orthonormalised ----

TEST_F(BadInput, ZeroTBL) {
  SetDatasetMatrix("T_B_L", "[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]");
  ExpectError(RunDs(), {"dataset.yaml", "T_B_L", "not a rigid motion"});
}

TEST_F(BadInput, MirroredTBL) {
  // A z-flip: re-orthonormalised and negated it had become a 180° yaw.
  SetDatasetMatrix("T_B_L", "[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 1.8, 0, 0, 0, 1]");
  ExpectError(RunDs(), {"dataset.yaml", "T_B_L", "mirror"});
}

TEST_F(BadInput, ScaledTBL) {
  SetDatasetMatrix("T_B_L", "[2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 1.8, 0, 0, 0, 1]");
  ExpectError(RunDs(), {"dataset.yaml", "T_B_L", "orthonormal"});
}

TEST_F(BadInput, ShearedTBC) {
  SetDatasetMatrix("T_B_C", "[1, 0.3, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1.7, 0, 0, 0, 1]");
  ExpectError(RunDs("--method fusion"), {"dataset.yaml", "T_B_C", "orthonormal"});
}

TEST_F(BadInput, MirroredTBC) {
  SetDatasetMatrix("T_B_C", "[-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1.7, 0, 0, 0, 1]");
  ExpectError(RunDs("--method fusion"), {"dataset.yaml", "T_B_C", "mirror"});
}

TEST_F(BadInput, TBLLastRowNotAffine) {
  SetDatasetMatrix("T_B_L", "[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1.8, 0, 0, 1, 1]");
  ExpectError(RunDs(), {"dataset.yaml", "T_B_L", "last row"});
}

TEST_F(BadInput, DatasetYamlZeroBytes) {
  WriteText(ds() / "dataset.yaml", "");
  ExpectError(RunDs(), {"dataset.yaml"});
}

TEST_F(BadInput, DatasetYamlListAsKey) {
  WriteText(ds() / "dataset.yaml", ReadText(ds() / "dataset.yaml") + "[a, b]: 1\n");
  ExpectError(RunDs(), {"dataset.yaml", "not a plain name"});
}

// ---- frames.csv and the other tables ----

TEST_F(BadInput, DuplicateFrameNumber) {
  SetFrameNumber(3, "2");
  ExpectError(RunDs(), {"frames.csv", "line 5", "frame", "appears twice"});
}

TEST_F(BadInput, OverflowingFrameNumber) {
  // 4294967301 had wrapped to 5 and overwritten frame 5's outputs.
  SetFrameNumber(7, "4294967301");
  ExpectError(RunDs(), {"frames.csv", "line 9", "frame", "4294967301"});
}

TEST_F(BadInput, NegativeFrameNumber) {
  SetFrameNumber(0, "-1");
  ExpectError(RunDs(), {"frames.csv", "line 2", "frame"});
}

TEST_F(BadInput, FramesCsvIsADirectory) {
  fs::remove(ds() / "frames.csv");
  fs::create_directory(ds() / "frames.csv");
  ExpectError(RunDs(), {"frames.csv", "is a directory"});
}

TEST_F(BadInput, PosesCsvIsAFifo) {
  fs::remove(ds() / "poses.csv");
  ASSERT_EQ(::mkfifo((ds() / "poses.csv").c_str(), 0600), 0);
  ExpectError(RunDs(), {"poses.csv", "not a regular file"});
}

TEST_F(BadInput, PosesCsvBadNumber) {
  std::string p = ReadText(ds() / "poses.csv");
  const size_t line3 = p.find('\n', p.find('\n') + 1) + 1;
  p.replace(line3, p.find(',', line3) - line3, "1e999");
  WriteText(ds() / "poses.csv", p);
  ExpectError(RunDs(), {"poses.csv", "line 3", "field 't'"});
}

// ---- Command line ----

TEST_F(BadInput, NegativeMaxFrames) {
  ExpectError(RunDs("--max-frames -5"), {"--max-frames"});
}

TEST_F(BadInput, UnknownOptionExitsOne) {
  ExpectError(RunDs("--frobnicate"), {"frobnicate"});
}

TEST_F(BadInput, MissingSubcommandExitsOne) {
  const Result r = Run("");
  EXPECT_EQ(r.code, 1) << r.all();
}

TEST_F(BadInput, UnknownMethodExitsOne) {
  ExpectError(RunDs("--method magic"), {"magic"});
}

// ---- --overwrite replaces only a previous lidvel output of the same kind, never an input ----

TEST_F(BadInput, RunOutputIsTheInputDataset) {
  const Result r = Run("run " + ds().string() + " -o " + ds().string() + " --overwrite");
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("input"), std::string::npos) << r.err;
}

TEST_F(BadInput, RunOutputDotDotIsTheParentOfUserFiles) {
  // -o X/sub/.. means X: a directory of the user's files, not a lidvel output.
  fs::create_directories(dir_ / "x" / "sub");
  WriteText(dir_ / "x" / "thesis.tex", "precious");
  const Result r = Run("run " + ds().string() + " -o " + (dir_ / "x" / "sub" / "..").string() + " --overwrite");
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("not a lidvel output"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(dir_ / "x" / "thesis.tex"), "precious");
}

TEST_F(BadInput, RunOutputContainsTheInput) {
  const Result r = Run("run " + ds().string() + " -o " + dir_.string() + " --overwrite");
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("contains the input"), std::string::npos) << r.err;
}

TEST_F(BadInput, RunOverwriteOfUserDirectoryRefused) {
  fs::create_directories(out());
  WriteText(out() / "notes.txt", "mine");
  const Result r = RunDs("--overwrite");
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("not a lidvel output"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(out() / "notes.txt"), "mine");
}

TEST_F(BadInput, RunOverwriteOfAnotherKindRefused) {
  // A dataset is not a run: --overwrite of a run must not replace it.
  fs::copy(Fixture() / "ds", out(), fs::copy_options::recursive);
  const Result r = RunDs("--overwrite");
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("is a lidvel dataset output"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(out() / "frames.csv"));
}

TEST_F(BadInput, RunOverwriteOfPreviousRunAllowed) {
  fs::copy(Fixture() / "run", out(), fs::copy_options::recursive);
  WriteText(out() / "stale.txt", "from before");
  const Result r = RunDs("--overwrite --max-frames 2");
  ASSERT_EQ(r.code, 0) << r.all();
  EXPECT_FALSE(fs::exists(out() / "stale.txt"));
  EXPECT_TRUE(fs::exists(out() / ".lidvel-output"));
}

TEST_F(BadInput, UserPartialDirectoryIsNotRemoved) {
  fs::create_directories(dir_ / "out.partial");
  WriteText(dir_ / "out.partial" / "keep.txt", "mine");
  const Result r = Shell(Bin() + "run " + ds().string() + " -o " + out().string(), dir_);
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("out.partial"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(dir_ / "out.partial" / "keep.txt"), "mine");
}

TEST_F(BadInput, DemoIntoCurrentDirectoryRefused) {
  fs::create_directories(dir_ / "home");
  WriteText(dir_ / "home" / "todo.txt", "mine");
  const Result r = Run("demo -o .", dir_ / "home");
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("current directory"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(dir_ / "home" / "todo.txt"), "mine");
}

TEST_F(BadInput, DemoIntoUserDirectoryRefused) {
  fs::create_directories(dir_ / "photos");
  WriteText(dir_ / "photos" / "cat.jpg", "meow");
  const Result r = Run("demo -o " + (dir_ / "photos").string());
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("not a lidvel output"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(dir_ / "photos" / "cat.jpg"), "meow");
}

TEST_F(BadInput, SimulateOverwriteOfARunRefused) {
  fs::copy(Fixture() / "run", out(), fs::copy_options::recursive);
  WriteText(dir_ / "s.yaml", kScenario);
  const Result r = Run("simulate " + (dir_ / "s.yaml").string() + " -o " + out().string() + " --overwrite");
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("is a lidvel run output"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(out() / "tracks.csv"));
}

TEST_F(BadInput, EvalOutputOverUserFileRefused) {
  fs::copy(Fixture() / "run", out(), fs::copy_options::recursive);
  WriteText(dir_ / "report.json", "mine");
  const Result r = Run("eval " + ds().string() + " " + out().string() + " -o " + (dir_ / "report.json").string());
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("report.json"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(dir_ / "report.json"), "mine");
}

// ---- Scenarios: values that would take hours or terabytes are refused up front ----

TEST_F(BadInput, ScenarioOfTerabytesRefusedWithTheEstimate) {
  WriteText(dir_ / "huge.yaml",
            "name: huge\nduration_s: 600\nframe_rate_hz: 50\n"
            "camera: {width: 8192, height: 8192, fx: 4000, fy: 4000, cx: 4096, cy: 4096}\n");
  const auto t0 = std::chrono::steady_clock::now();
  const Result r = Run("simulate " + (dir_ / "huge.yaml").string() + " -o " + out().string());
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
  ExpectError(r, {"huge.yaml", "30000 frames", "GB", "limit"});
}

TEST_F(BadInput, ScenarioIsAFifo) {
  ASSERT_EQ(::mkfifo((dir_ / "s.yaml").c_str(), 0600), 0);
  ExpectError(Run("simulate " + (dir_ / "s.yaml").string() + " -o " + out().string()), {"s.yaml", "not a regular file"});
}

TEST_F(BadInput, ScenarioIsADirectory) {
  fs::create_directory(dir_ / "s.yaml");
  ExpectError(Run("simulate " + (dir_ / "s.yaml").string() + " -o " + out().string()), {"s.yaml", "is a directory"});
}

// ---- eval: a wrong dataset is an error, not RMSE 0.000 over n = 0 ----

TEST_F(BadInput, EvalAgainstTheWrongDataset) {
  fs::copy(Fixture() / "run", out(), fs::copy_options::recursive);
  // Truth of another drive over the same frames: no returns of any object where this run has
  // its tracks (every point labelled static), so no (object, frame) can match.
  for (const auto& e : fs::directory_iterator(ds() / "gt" / "labels"))
    WriteText(e.path(), std::string(fs::file_size(e.path()), '\0'));
  const Result r = Run("eval " + ds().string() + " " + out().string());
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("n = 0"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out() / "metrics.json"));
}

TEST_F(BadInput, EvalRunJsonNotLidvel) {
  fs::copy(Fixture() / "run", out(), fs::copy_options::recursive);
  WriteText(out() / "run.json", "{\"options\": 3}\n");
  const Result r = Run("eval " + ds().string() + " " + out().string());
  EXPECT_EQ(r.code, 1) << r.all();
  EXPECT_NE(r.err.find("run.json"), std::string::npos) << r.err;
}

// ---- Interrupts: SIGINT and SIGTERM stop cleanly, nothing half-written ----

class Interrupt : public BadInput, public ::testing::WithParamInterface<const char*> {};

TEST_P(Interrupt, StopsCleanlyAndRemovesPartial) {
  // Long enough to be mid-way when the signal comes (about a minute to simulate).
  WriteText(dir_ / "long.yaml", "name: long\nduration_s: 60\ncamera: {width: 320, height: 120, fx: 200, fy: 200, cx: 160, cy: 60}\n");
  // The signal is sent once the staging directory exists: the handlers are installed by then (a
  // signal during the dynamic loading of the libraries, before main, kills as it always would).
  const std::string partial = (dir_ / "out.partial").string();
  const std::string cmd = "sh -c '" + std::string(LIDVEL_BINARY) + " simulate " + (dir_ / "long.yaml").string() + " -o " +
                          out().string() + " & p=$!; i=0; while [ ! -d " + partial + " ] && [ $i -lt 600 ]; do sleep 0.1; i=$((i+1)); done; " +
                          "sleep 0.5; kill -" + GetParam() + " $p; wait $p'";
  const Result r = Shell(cmd, dir_);
  EXPECT_EQ(r.code, 128 + (std::string(GetParam()) == "INT" ? 2 : 15)) << r.all();
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out()));
  EXPECT_FALSE(AnyPartial(dir_));
}

INSTANTIATE_TEST_SUITE_P(Signals, Interrupt, ::testing::Values("INT", "TERM"));

// ---- --config: found by fuzz/fuzz_config.cpp ----

TEST_F(BadInput, ConfigWithAMappingAsKey) {
  WriteText(dir_ / "c.yaml", "{}: 1\n");
  ExpectError(RunDs("--config " + (dir_ / "c.yaml").string()), {"c.yaml", "plain option name"});
}

TEST_F(BadInput, ConfigIsAFifo) {
  ASSERT_EQ(::mkfifo((dir_ / "c.yaml").c_str(), 0600), 0);
  ExpectError(RunDs("--config " + (dir_ / "c.yaml").string()), {"c.yaml", "not a regular file"});
}
