// The outputs of the feri command: errors name the user's path, a killed render leaves
// nothing behind, and video streams through pipes.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>

#include "tests/scratch_dir.h"

namespace fs = std::filesystem;

namespace {

struct Result {
  int status;
  std::string out;
};

Result sh(const std::string& cmd) {
  Result r{-1, ""};
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.out.append(buf, n);
  r.status = pclose(p);
  return r;
}

bool ok(const Result& r) { return WIFEXITED(r.status) && WEXITSTATUS(r.status) == 0; }

std::string q(const fs::path& p) {
  std::string s(1, '\'');
  s += p.string();
  s += '\'';
  return s;
}

// A FAP file of `frames` frames opening the jaw and back.
fs::path write_fap(const fs::path& p, int frames) {
  std::ofstream o(p);
  o << "2.1 jaw 25 " << frames << "\n";
  std::string mask;
  for (int i = 1; i <= 68; ++i) mask += std::string(i > 1 ? " " : "") + (i == 3 ? "1" : "0");
  for (int k = 0; k < frames; ++k) o << mask << "\n" << k << " " << (k % 20) * 20 << "\n";
  return p;
}

}  // namespace

TEST(Outputs, AnErrorNamesTheOutputNotItsTemporaryFile) {
  const ScratchDir s("feri-outputs");
  const fs::path out = s.dir / "o9.mp4";
  const Result r = sh(std::string(FERI_BIN) + " render -q " + q(write_fap(s.dir / "a.fap", 2)) + " -o " + q(out) +
                   " --audio " + q(s.dir / "no-such-sound.wav"));
  EXPECT_FALSE(ok(r)) << r.out;
  EXPECT_NE(r.out.find(out.string() + ": sound track"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(".part"), std::string::npos) << r.out;
  for (const auto& e : fs::directory_iterator(s.dir)) EXPECT_EQ(e.path().filename(), "a.fap") << "left behind: " << e.path();
}

// An output that exists and is not a regular file is written, not replaced: `-o /dev/null`
// run as root once turned /dev/null into a regular file that later readers read back.
TEST(Outputs, ADeviceOrAPipeIsWrittenNotReplaced) {
  const ScratchDir s("feri-outputs-device");
  const std::string convert = std::string(FERI_BIN) + " convert " + q(write_fap(s.dir / "a.fap", 10)) + " -o ";
  ASSERT_TRUE(ok(sh(convert + q(s.dir / "file.fap"))));
  ASSERT_GT(fs::file_size(s.dir / "file.fap"), 0u);
  // A named pipe, read by cat into a file: it gets the same bytes and stays a pipe.
  const fs::path fifo = s.dir / "pipe.fap";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  const Result r = sh("timeout 60 cat " + q(fifo) + " > " + q(s.dir / "read.fap") + " & " + convert + q(fifo) + "; wait");
  EXPECT_TRUE(ok(r)) << r.out;
  EXPECT_TRUE(fs::is_fifo(fifo));
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(slurp(s.dir / "read.fap"), slurp(s.dir / "file.fap"));
  // A character device (a null device of its own, which needs root to make).
  const fs::path null = s.dir / "null";
  if (mknod(null.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) GTEST_SKIP() << "mknod needs root: the device case is not run";
  const Result n = sh(convert + q(null));
  EXPECT_TRUE(ok(n)) << n.out;
  EXPECT_TRUE(fs::is_character_file(null));
}

TEST(Outputs, ARenderKilledWithSigkillLeavesNoFile) {
  const ScratchDir s("feri-outputs");
  const fs::path fap = write_fap(s.dir / "long.fap", 3000), outdir = s.dir / "out";
  fs::create_directories(outdir);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string out = (outdir / "killed.mkv").string();
    freopen("/dev/null", "w", stderr);
    execl(FERI_BIN, FERI_BIN, "render", "-q", fap.c_str(), "-o", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until the render writes frames into its temporary file (an open descriptor on a
  // file in outdir), then kill it.
  bool writing = false;
  for (int i = 0; i < 1200 && !writing; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
      const std::string target = fs::read_symlink(e.path(), ec).string();
      struct stat st {};
      if (target.rfind(outdir.string(), 0) == 0 && stat(e.path().c_str(), &st) == 0 && st.st_size > 0) writing = true;
    }
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) FAIL() << "the render ended before it was killed (status " << status << ")";
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(writing) << "the render never wrote into " << outdir;
  ASSERT_TRUE(WIFSIGNALED(status));
  for (const auto& e : fs::directory_iterator(outdir)) ADD_FAILURE() << "left behind: " << e.path();
}

TEST(Outputs, VideoStreamsThroughAPipeIntoFfprobe) {
  if (!ok(sh("command -v ffprobe"))) GTEST_SKIP() << "ffprobe is absent (Debian's ffmpeg package; scripts/setup installs it)";
  const ScratchDir s("feri-outputs");
  const fs::path fap = write_fap(s.dir / "six.fap", 6);
  for (const char* kind : {"ffv1", "h264-mkv", "ts", "y4m"}) {
    SCOPED_TRACE(kind);
    const Result r = sh(std::string(FERI_BIN) + " render -q - -o - --kind " + kind + " < " + q(fap) +
                     " | ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 -");
    ASSERT_TRUE(ok(r)) << r.out;
    EXPECT_EQ(r.out.substr(0, r.out.find('\n')), "6") << r.out;  // MPEG-TS lists the stream twice (program and stream)
  }
  // MP4 cannot stream: refused on a pipe, saying what does, before writing anything.
  const Result mp4 = sh(std::string(FERI_BIN) + " render -q " + q(fap) + " -o - --kind h264 2>&1 | cat");
  EXPECT_EQ(mp4.out.rfind("feri: error: -: MP4 needs a file it can seek in", 0), 0u) << mp4.out;
  EXPECT_NE(mp4.out.find("use --kind ffv1, h264-mkv, ts or y4m to stream"), std::string::npos) << mp4.out;
}

TEST(Outputs, TrackReadsVideoFromStandardInput) {
  const ScratchDir s("feri-outputs");
  const fs::path fap = write_fap(s.dir / "ten.fap", 10), out = s.dir / "tracked.fap";
  const Result r = sh(std::string(FERI_BIN) + " render -q " + q(fap) + " -o - --kind ffv1 | " + FERI_BIN + " track -q - -o " + q(out));
  ASSERT_TRUE(ok(r)) << r.out;
  std::ifstream in(out);
  std::string version, name, rate;
  int declared = -1;
  in >> version >> name >> rate >> declared;
  EXPECT_EQ(name, "stdin");
  EXPECT_EQ(rate, "25");
  EXPECT_EQ(declared, 10);

  // With --debug the video is read twice: standard input is copied once, and the result is
  // the file's.
  const fs::path video = s.dir / "ten.mkv", piped = s.dir / "piped.fap", named = s.dir / "named.fap";
  ASSERT_TRUE(ok(sh(std::string(FERI_BIN) + " render -q " + q(fap) + " -o " + q(video))));
  const std::string track = std::string(FERI_BIN) + " track -q --name ten ";
  ASSERT_TRUE(ok(sh(track + "- -o " + q(piped) + " --debug " + q(s.dir / "piped.mkv") + " < " + q(video))));
  ASSERT_TRUE(ok(sh(track + q(video) + " -o " + q(named) + " --debug " + q(s.dir / "named.mkv"))));
  const auto bytes = [](const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  EXPECT_EQ(bytes(piped), bytes(named));
  EXPECT_EQ(bytes(s.dir / "piped.mkv"), bytes(s.dir / "named.mkv"));
  const Result junk = sh("echo junk | " + track + "- -o " + q(s.dir / "junk.fap") + " --debug " + q(s.dir / "junk.mkv"));
  EXPECT_FALSE(ok(junk));
  EXPECT_EQ(junk.out.rfind("feri: error: -: ", 0), 0u) << junk.out;
  EXPECT_FALSE(fs::exists(s.dir / "junk.fap"));
  EXPECT_FALSE(fs::exists(s.dir / "junk.mkv"));
}
