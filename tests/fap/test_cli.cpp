// End-to-end tests of the feri command line: info, check, convert, dump, plot, stdin, and
// that an error leaves no output file behind.
#include <nlohmann/json.hpp>

#include "test_util.h"

using namespace feri_test;

namespace {

std::string vec(const std::string& name) { return (fs::path(FERI_TEST_VECTORS) / name).string(); }

// A 25 fps stream of 5 frames (numbers 0..4): FAP 3 goes 0, 10, 20, 30, 40; FAP 4 is -8
// in frame 0 only (then masked); FAP 1 is set in frame 2.
std::string ramp() {
  std::string t = "2.1 ramp 25 5\n";
  for (int i = 0; i < 5; ++i) {
    if (i == 0)
      t += mask({3, 4}) + "\n0 0 -8\n";
    else if (i == 2)
      t += mask({1, 3}) + "\n2 5 0 63 0 20\n";
    else
      t += mask({3}) + "\n" + std::to_string(i) + " " + std::to_string(10 * i) + "\n";
  }
  return t;
}

std::vector<fs::path> entries(const fs::path& d) {
  std::vector<fs::path> v;
  for (const auto& e : fs::directory_iterator(d)) v.push_back(e.path().filename());
  return v;
}

}  // namespace

TEST(Cli, HelpForEveryCommand) {
  for (const char* c : {"info", "dump", "check", "convert", "plot"}) {
    Result r = run(feri() + " " + c + " --help");
    EXPECT_EQ(r.code, 0) << c;
    EXPECT_NE(r.out.find("--help"), std::string::npos) << c;
  }
  EXPECT_NE(run(feri()).code, 0);  // a subcommand is required
  EXPECT_NE(run(feri() + " frobnicate").code, 0);
}

TEST(Cli, InfoJson) {
  TempDir d;
  spit(d / "ramp.fap", ramp());
  Result r = run(feri() + " info --json " + q((d / "ramp.fap").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["file"], (d / "ramp.fap").string());
  EXPECT_EQ(j["version"], "2.1");
  EXPECT_EQ(j["name"], "ramp");
  EXPECT_EQ(j["fps"], 25.0);
  EXPECT_EQ(j["rate"]["num"], 25);
  EXPECT_EQ(j["rate"]["den"], 1);
  EXPECT_EQ(j["declared_frames"], 5);
  EXPECT_EQ(j["frames"], 5);
  EXPECT_EQ(j["first_frame_number"], 0);
  EXPECT_EQ(j["last_frame_number"], 4);
  EXPECT_DOUBLE_EQ(j["duration_s"].get<double>(), 0.2);
  EXPECT_EQ(j["viseme_frames"], 1);
  EXPECT_EQ(j["expression_frames"], 0);
  EXPECT_EQ(j["warnings"], 0);
  ASSERT_EQ(j["faps"].size(), 2u);
  const auto& f3 = j["faps"][0];
  EXPECT_EQ(f3["fap"], 3);
  EXPECT_EQ(f3["name"], "open_jaw");
  EXPECT_EQ(f3["unit"], "MNS");
  EXPECT_EQ(f3["frames"], 5);
  EXPECT_EQ(f3["min"], 0.0);
  EXPECT_EQ(f3["max"], 40.0);
  EXPECT_EQ(f3["moves"], true);
  const auto& f4 = j["faps"][1];
  EXPECT_EQ(f4["fap"], 4);
  EXPECT_EQ(f4["frames"], 1);
  EXPECT_EQ(f4["min"], -8.0);
}

TEST(Cli, InfoJsonNtscRate) {
  TempDir d;
  spit(d / "n.fap", "2.1 n 29.97 0\n");
  Result r = run(feri() + " info --json " + q((d / "n.fap").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["rate"]["num"], 30000);
  EXPECT_EQ(j["rate"]["den"], 1001);
  EXPECT_EQ(j["frames"], 0);
}

TEST(Cli, InfoText) {
  Result r = run(feri() + " info " + q(vec("crlf.fap")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("version"), std::string::npos);
  EXPECT_NE(r.out.find("open_jaw"), std::string::npos);
}

TEST(Cli, CheckExitCodes) {
  TempDir d;
  spit(d / "ramp.fap", ramp());
  spit(d / "warn.fap", "2.1 w 25 9\n" + mask({3}) + "\n0 1\n");
  spit(d / "bad.fap", "2.1 b 25 1\n" + mask({3}) + "\n0 inf\n");
  Result ok = run(feri() + " check " + q((d / "ramp.fap").string()));
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("valid"), std::string::npos);
  EXPECT_EQ(run(feri() + " check -q " + q((d / "ramp.fap").string())).out, "");
  EXPECT_EQ(run(feri() + " check --strict " + q((d / "ramp.fap").string())).code, 0);
  Result w = run(feri() + " check " + q((d / "warn.fap").string()));
  EXPECT_EQ(w.code, 3) << w.err;
  EXPECT_NE(w.err.find((d / "warn.fap").string() + ":1: warning: header declares 9 frames, the file has 1 [W02]"), std::string::npos)
      << w.err;
  EXPECT_EQ(run(feri() + " check --strict " + q((d / "warn.fap").string())).code, 1);
  Result b = run(feri() + " check " + q((d / "bad.fap").string()));
  EXPECT_EQ(b.code, 1);
  EXPECT_NE(b.err.find((d / "bad.fap").string() + ":3:3: error: FAP 3 (open_jaw): non-finite value 'inf' [E10]"), std::string::npos)
      << b.err;
  Result missing = run(feri() + " check " + q((d / "missing.fap").string()));
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("missing.fap"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("[E00]"), std::string::npos) << missing.err;
  EXPECT_EQ(run(feri() + " check " + q(d.path().string())).code, 2);  // a folder
  EXPECT_EQ(run(feri() + " check " + q(vec("greta69.fap"))).code, 3);
}

TEST(Cli, ConvertRoundTripKeepsFrames) {
  TempDir d;
  spit(d / "ramp.fap", ramp());
  std::string out = (d / "out.fap").string();
  Result r = run(feri() + " convert " + q((d / "ramp.fap").string()) + " -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.err;
  fap::Stream a = fap::read_stream((d / "ramp.fap").string());
  fap::Stream b = parse(slurp(out), true).stream;  // canonical output passes strict mode
  EXPECT_EQ(b.header.name, "ramp");
  EXPECT_EQ(b.header.declared, 5);
  EXPECT_EQ(b.frames, a.frames);
  EXPECT_EQ(slurp(out), fap::write_string(a));
  // Converting the output again gives the same bytes.
  std::string out2 = (d / "out2.fap").string();
  ASSERT_EQ(run(feri() + " convert " + q(out) + " -o " + q(out2)).code, 0);
  EXPECT_EQ(slurp(out2), slurp(out));
}

TEST(Cli, ConvertFps50DoublesFrames) {
  TempDir d;
  spit(d / "ramp.fap", ramp());
  std::string out = (d / "50.fap").string();
  Result r = run(feri() + " convert " + q((d / "ramp.fap").string()) + " -o " + q(out) + " --fps 50");
  ASSERT_EQ(r.code, 0) << r.err;
  auto p = parse(slurp(out));
  EXPECT_TRUE(p.warnings.empty());  // the header count agrees with the frames
  EXPECT_EQ(p.stream.header.rate, (fap::Rational{50, 1}));
  // 5 frames at 25 fps span 4/25 s: 9 frames at 50 fps, the last at the same time.
  EXPECT_EQ(p.stream.header.declared, 9);
  ASSERT_EQ(p.stream.frames.size(), 9u);
  for (int k = 0; k < 9; ++k) {
    const fap::Frame& f = p.stream.frames[size_t(k)];
    EXPECT_EQ(f.number, k);
    ASSERT_TRUE(f.has(3)) << k;
    EXPECT_DOUBLE_EQ(f.value(3), 5.0 * k) << "frame " << k;  // 0, 5, 10, ... interpolated
    ASSERT_TRUE(f.has(4)) << k;
    EXPECT_EQ(f.value(4), -8) << "frame " << k;  // held: masked after frame 0
  }
  // Back to 25 fps: the original values.
  std::string back = (d / "25.fap").string();
  ASSERT_EQ(run(feri() + " convert " + q(out) + " -o " + q(back) + " --fps 25").code, 0);
  auto p25 = parse(slurp(back));
  ASSERT_EQ(p25.stream.frames.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(p25.stream.frames[size_t(i)].value(3), 10.0 * i);
  EXPECT_NE(run(feri() + " convert " + q((d / "ramp.fap").string()) + " -o " + q(out) + " --fps 0").code, 0);
}

TEST(Cli, ConvertFpsNtsc) {
  TempDir d;
  spit(d / "ramp.fap", ramp());
  std::string out = (d / "ntsc.fap").string();
  ASSERT_EQ(run(feri() + " convert " + q((d / "ramp.fap").string()) + " -o " + q(out) + " --fps 30000/1001").code, 0);
  auto p = parse(slurp(out));
  EXPECT_TRUE(p.warnings.empty());
  EXPECT_EQ(p.stream.header.rate, (fap::Rational{30000, 1001}));
  EXPECT_EQ(p.stream.header.rate_text, "29.97");
  EXPECT_EQ(size_t(p.stream.header.declared), p.stream.frames.size());
  // 4/25 s = 0.16 s at 29.97 fps: floor(0.16 * 29.97) + 1 = 5 frames.
  EXPECT_EQ(p.stream.frames.size(), 5u);
}

TEST(Cli, ConvertDialectsAndPolicies) {
  TempDir d;
  std::string in = (d / "in.fap").string();
  spit(in, "2.1 dec take 12.5 2\n" + mask({1, 3, 4}) + "\n0 1 2 3 0 2.5 -1.25\n" + mask({3}) + "\n1 7\n");
  std::string x = (d / "x.fap").string(), g = (d / "g.fap").string(), z = (d / "z.fap").string();
  Result rx = run(feri() + " convert " + q(in) + " -o " + q(x) + " --dialect xface");
  ASSERT_EQ(rx.code, 0) << rx.err;
  EXPECT_EQ(rx.err.find("rounded"), std::string::npos) << rx.err;  // Xface reads decimals (atof)
  EXPECT_NE(rx.err.find("note: header name written as one token"), std::string::npos) << rx.err;
  EXPECT_NE(rx.err.find("12.5 fps plays at 12"), std::string::npos) << rx.err;
  EXPECT_EQ(slurp(x).substr(0, 22), "2.1 dec_take 12.5 2\n" + mask({1, 3, 4}).substr(0, 2));
  auto px = parse(slurp(x), true);
  EXPECT_EQ(px.stream.frames[0].value(3), 2.5);
  EXPECT_EQ(px.stream.frames[0].value(4), -1.25);
  EXPECT_TRUE(px.stream.frames[0].has(1));
  Result rg = run(feri() + " convert " + q(in) + " -o " + q(g) + " --dialect greta");
  ASSERT_EQ(rg.code, 0) << rg.err;
  EXPECT_NE(rg.err.find("FAP 1/2"), std::string::npos) << rg.err;
  EXPECT_NE(rg.err.find("2 decimal values rounded"), std::string::npos) << rg.err;
  EXPECT_EQ(slurp(g).find('.', 18), std::string::npos);  // no decimals after the header's "2.1 dec take 12.5"
  auto pg = parse(slurp(g));
  ASSERT_EQ(pg.warnings.size(), 2u);
  EXPECT_EQ(pg.warnings[0].code, "W01");
  EXPECT_FALSE(pg.stream.frames[0].has(1));
  EXPECT_EQ(run(feri() + " check " + q(g)).code, 3);
  // --policy zero fills masked FAPs (with 0) and marks them transmitted.
  ASSERT_EQ(run(feri() + " convert " + q(in) + " -o " + q(z) + " --policy zero").code, 0);
  auto pz = parse(slurp(z), true);
  EXPECT_TRUE(pz.stream.frames[1].has(4));
  EXPECT_EQ(pz.stream.frames[1].value(4), 0);
  ASSERT_EQ(run(feri() + " convert " + q(in) + " -o " + q(z) + " --policy hold").code, 0);
  EXPECT_EQ(parse(slurp(z), true).stream.frames[1].value(4), -1.25);
  EXPECT_NE(run(feri() + " convert " + q(in) + " -o " + q(z) + " --dialect mpeg").code, 0);
}

TEST(Cli, PlotWritesAPng) {
  TempDir d;
  spit(d / "ramp.fap", ramp());
  std::string png = (d / "curves.png").string();
  Result r = run(feri() + " plot " + q((d / "ramp.fap").string()) + " -o " + q(png) + " --faps 3,lower_t_midlip");
  ASSERT_EQ(r.code, 0) << r.err;
  std::string b = slurp(png);
  ASSERT_GT(b.size(), 8u);
  EXPECT_EQ(b.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  Result def = run(feri() + " plot " + q(vec("crlf.fap")) + " -o " + q(png));
  EXPECT_EQ(def.code, 0) << def.err;
  EXPECT_EQ(slurp(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(run(feri() + " plot " + q((d / "ramp.fap").string()) + " -o " + q(png) + " --faps 69").code, 2);
  EXPECT_EQ(run(feri() + " plot " + q((d / "ramp.fap").string()) + " -o " + q(png) + " --faps nose").code, 2);
}

TEST(Cli, StandardInput) {
  std::string f = vec("crlf.fap");
  Result file = run(feri() + " dump " + q(f));
  ASSERT_EQ(file.code, 0) << file.err;
  Result in = run(feri() + " dump - < " + q(f));
  EXPECT_EQ(in.code, 0) << in.err;
  EXPECT_EQ(in.out, file.out);
  // Through a pipe (short reads), both ways.
  Result pipe = run("cat " + q(f) + " | " + feri() + " convert - -o - | " + feri() + " dump -");
  EXPECT_EQ(pipe.code, 0) << pipe.err;
  EXPECT_EQ(lines_of(pipe.out).size(), lines_of(file.out).size());
  Result check = run(feri() + " check - < " + q(f));
  EXPECT_EQ(check.code, 0);
  EXPECT_NE(check.out.find("<stdin>"), std::string::npos) << check.out;
  Result bad = run("printf '2.1 x 25 1\\n' | " + feri() + " check -");
  EXPECT_EQ(bad.code, 3);
  EXPECT_NE(bad.err.find("<stdin>:1: warning:"), std::string::npos) << bad.err;
}

TEST(Cli, LargeInputThroughAPipe) {
  // About 3 MB through a pipe: reads are short and lines straddle every read.
  TempDir d;
  std::string t = "2.1 big 25 20000\r\n";
  for (int i = 0; i < 20000; ++i) t += mask({3, 48}) + "\r\n" + std::to_string(i) + " " + std::to_string(i % 500) + " -" + std::to_string(i % 77) + "\r\n";
  spit(d / "big.fap", t);
  Result a = run(feri() + " dump " + q((d / "big.fap").string()));
  Result b = run("cat " + q((d / "big.fap").string()) + " | " + feri() + " dump -");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_TRUE(a.out == b.out);
  EXPECT_EQ(lines_of(a.out).size(), 20001u);
  EXPECT_EQ(lines_of(a.out)[0], "# version=2.1 fps=25 declared=20000 frames=20000");
}

TEST(Cli, AnErrorLeavesNoOutputFile) {
  TempDir d;
  // The error is in the third frame, after output has begun.
  std::string bad = "2.1 late 25 3\n" + mask({3}) + "\n0 1\n" + mask({3}) + "\n1 2\n" + mask({3}) + "\n2 nan\n";
  spit(d / "bad.fap", bad);
  std::string in = (d / "bad.fap").string();
  fs::path out = d / "out.fap";
  auto clean = [&](const char* what) {
    EXPECT_FALSE(fs::exists(out)) << what;
    for (const auto& e : entries(d.path()))
      EXPECT_EQ(e.string().find(".part"), std::string::npos) << what << ": leftover " << e;
  };
  Result c = run(feri() + " convert " + q(in) + " -o " + q(out.string()));
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find(in + ":7:3: error:"), std::string::npos) << c.err;
  clean("convert file");
  Result s = run(feri() + " convert - -o " + q(out.string()) + " < " + q(in));
  EXPECT_EQ(s.code, 1);
  EXPECT_NE(s.err.find("<stdin>:7:3: error:"), std::string::npos) << s.err;
  clean("convert stdin");
  Result f = run(feri() + " convert - -o " + q(out.string()) + " --fps 50 < " + q(in));
  EXPECT_EQ(f.code, 1);
  clean("convert stdin --fps");
  out = d / "out.tsv";
  EXPECT_EQ(run(feri() + " dump " + q(in) + " -o " + q(out.string())).code, 1);
  clean("dump");
  out = d / "out.png";
  EXPECT_EQ(run(feri() + " plot " + q(in) + " -o " + q(out.string())).code, 1);
  clean("plot");
  // An existing output survives a failed conversion untouched.
  out = d / "out.fap";
  spit(out, "previous");
  EXPECT_EQ(run(feri() + " convert - -o " + q(out.string()) + " < " + q(in)).code, 1);
  EXPECT_EQ(slurp(out), "previous");
  fs::remove(out);
  clean("existing output");
  // Output into a folder that does not exist: an error, nothing written.
  Result nf = run(feri() + " convert " + q(vec("crlf.fap")) + " -o " + q((d / "no/such/out.fap").string()));
  EXPECT_NE(nf.code, 0);
  EXPECT_NE(nf.err.find("does not exist"), std::string::npos) << nf.err;
}

TEST(Cli, DumpToFile) {
  TempDir d;
  std::string out = (d / "d.tsv").string();
  ASSERT_EQ(run(feri() + " dump " + q(vec("crlf.fap")) + " -o " + q(out)).code, 0);
  EXPECT_EQ(slurp(out), slurp(vec("crlf.tsv")));
}
