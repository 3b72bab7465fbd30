// The manifest's two forms, its errors (each with its line) and the option words.
#include <gtest/gtest.h>

#include "feri/batch/manifest.h"

using feri::batch::parse_manifest;
using feri::batch::split_words;

TEST(Manifest, TsvRowsWithOptionalColumnsInAnyOrder) {
  const auto m = parse_manifest(
      "# jobs\noutput\tfap\tface\toptions\na.mkv\ta.fap\t\t\n\nb.mp4\tb.fap\tx.jpg; y.json\t--size 320x240 --crf 20\n");
  ASSERT_TRUE(m.errors.empty()) << m.errors[0].message;
  ASSERT_EQ(m.jobs.size(), 2u);
  EXPECT_EQ(m.jobs[0].fap, "a.fap");
  EXPECT_EQ(m.jobs[0].output, "a.mkv");
  EXPECT_TRUE(m.jobs[0].faces.empty());
  EXPECT_EQ(m.jobs[0].line, 3);
  EXPECT_EQ(m.jobs[1].row, 1);
  EXPECT_EQ(m.jobs[1].line, 5);
  EXPECT_EQ(m.jobs[1].faces, (std::vector<std::string>{"x.jpg", "y.json"}));
  EXPECT_EQ(m.jobs[1].options, (std::vector<std::string>{"--size", "320x240", "--crf", "20"}));
}

TEST(Manifest, TsvShortRowsLeaveOptionalColumnsEmptyAndCrlfIsRead) {
  const auto m = parse_manifest("fap\toutput\tface\r\na.fap\ta.mkv\r\n");
  ASSERT_TRUE(m.errors.empty());
  ASSERT_EQ(m.jobs.size(), 1u);
  EXPECT_EQ(m.jobs[0].output, "a.mkv");
}

TEST(Manifest, TsvHeaderProblemsAreNamed) {
  auto m = parse_manifest("fap\tout\n");
  ASSERT_EQ(m.errors.size(), 2u);
  EXPECT_NE(m.errors[0].message.find("unknown column 'out'"), std::string::npos);
  EXPECT_NE(m.errors[1].message.find("no 'output' column"), std::string::npos);
  EXPECT_EQ(m.errors[0].line, 1);
  m = parse_manifest("fap\toutput\tfap\n");
  ASSERT_EQ(m.errors.size(), 1u);
  EXPECT_NE(m.errors[0].message.find("appears twice"), std::string::npos);
}

TEST(Manifest, EveryBadRowIsReportedWithItsLine) {
  const auto m = parse_manifest("fap\toutput\toptions\n\ta.mkv\n b.fap \t\nc.fap\tc.mkv\t--size 'open\nd.fap\td.mkv\tx\ty\n");
  ASSERT_EQ(m.errors.size(), 4u);
  EXPECT_EQ(m.errors[0].line, 2);
  EXPECT_NE(m.errors[0].message.find("no FAP file"), std::string::npos);
  EXPECT_EQ(m.errors[1].line, 3);
  EXPECT_NE(m.errors[1].message.find("no output"), std::string::npos);
  EXPECT_EQ(m.errors[2].line, 4);
  EXPECT_NE(m.errors[2].message.find("unterminated ' quote"), std::string::npos);
  EXPECT_EQ(m.errors[3].line, 5);
  EXPECT_NE(m.errors[3].message.find("4 fields"), std::string::npos);
  EXPECT_TRUE(m.jobs.empty());
}

TEST(Manifest, JsonLines) {
  const auto m = parse_manifest(
      "{\"fap\": \"a.fap\", \"output\": \"a.mkv\"}\n"
      "{\"fap\": \"b.fap\", \"output\": \"b.mkv\", \"face\": [\"x.jpg\", \"y.json\"], \"options\": [\"--size\", \"32 0\"]}\n"
      "{\"fap\": \"c.fap\", \"output\": \"c.mkv\", \"face\": \"x.jpg;z.png\", \"options\": \"--crf 3\"}\n");
  ASSERT_TRUE(m.errors.empty()) << m.errors[0].message;
  ASSERT_EQ(m.jobs.size(), 3u);
  EXPECT_EQ(m.jobs[1].faces, (std::vector<std::string>{"x.jpg", "y.json"}));
  EXPECT_EQ(m.jobs[1].options, (std::vector<std::string>{"--size", "32 0"}));  // words as given
  EXPECT_EQ(m.jobs[2].faces, (std::vector<std::string>{"x.jpg", "z.png"}));
  EXPECT_EQ(m.jobs[2].options, (std::vector<std::string>{"--crf", "3"}));
}

TEST(Manifest, JsonLinesErrors) {
  const auto m = parse_manifest(
      "{\"fap\": \"a.fap\", \"output\": \"a.mkv\", \"colour\": 1}\n"
      "{\"fap\": 3, \"output\": \"b.mkv\"}\n"
      "{\"fap\": \"c.fap\"\n"
      "[1]\n"
      "{\"fap\": \"e.fap\", \"output\": \"e.mkv\"}\n");
  ASSERT_EQ(m.errors.size(), 4u);
  EXPECT_NE(m.errors[0].message.find("unknown key 'colour'"), std::string::npos);
  EXPECT_NE(m.errors[1].message.find("'fap' must be a string"), std::string::npos);
  EXPECT_EQ(m.errors[2].line, 3);
  EXPECT_NE(m.errors[3].message.find("expected a JSON object"), std::string::npos);
  ASSERT_EQ(m.jobs.size(), 1u);
  EXPECT_EQ(m.jobs[0].line, 5);
  EXPECT_EQ(m.jobs[0].row, 0);
}

TEST(Manifest, EmptyIsAnError) {
  EXPECT_EQ(parse_manifest("").errors.size(), 1u);
  EXPECT_EQ(parse_manifest("# only a comment\n\n").errors.size(), 1u);
  EXPECT_TRUE(parse_manifest("fap\toutput\n").errors.empty());  // a header alone: no jobs, no error
}

TEST(Manifest, ErrorsAreFormattedWithFileAndLine) {
  EXPECT_EQ(feri::batch::format_errors("m.tsv", {{4, "bad"}, {0, "empty"}}), "m.tsv:4: bad\nm.tsv: empty\n");
}

TEST(SplitWords, AsAShellSplitsThem) {
  EXPECT_EQ(split_words("  a  'b c' \"d \\\"e\\\" \\x\" f\\ g ''"),
            (std::vector<std::string>{"a", "b c", "d \"e\" \\x", "f g", ""}));
  EXPECT_TRUE(split_words("").empty());
  EXPECT_THROW(split_words("a \"b"), std::invalid_argument);
  EXPECT_THROW(split_words("a\\"), std::invalid_argument);
}
