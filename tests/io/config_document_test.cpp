// The configuration reader: the YAML subset (what OpenCV's FileStorage writes and what people
// write by hand) and JSON, and one-line refusals naming the file and line.

#include "minemap/io/config_document.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "minemap/core/error.hpp"
#include "support/test_data.hpp"
#include "test_files.hpp"

namespace minemap::io {
namespace {

using nlohmann::json;

json yaml(const std::string& text) { return parse_config_yaml(text, "c.yaml", "test file"); }

TEST(ConfigDocument, ReadsWhatOpenCvWrites) {
  cv::FileStorage out(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  const std::vector<double> many(20, 517.30000000000001);  // wrapped over several lines
  out << "scale" << 5000.0 << "flag" << 1 << "many" << many << "name"
      << "a b: c"
      << "quote"
      << "O'Brien";
  out << "camera"
      << "{"
      << "fx" << 1e-20 << "d" << std::vector<double>{0.0, -1.5} << "}";
  const json doc = yaml(out.releaseAndGetString());
  EXPECT_EQ(doc["scale"].get<double>(), 5000.0);
  EXPECT_TRUE(doc["flag"].is_number_integer());
  ASSERT_EQ(doc["many"].size(), 20u);
  for (const json& v : doc["many"]) EXPECT_EQ(v.get<double>(), 517.30000000000001);
  EXPECT_EQ(doc["name"], "a b: c");
  EXPECT_EQ(doc["quote"], "O'Brien");
  EXPECT_EQ(doc["camera"]["fx"].get<double>(), 1e-20);
  EXPECT_EQ(doc["camera"]["d"], json::array({0.0, -1.5}));
}

TEST(ConfigDocument, ReadsHandWrittenYaml) {
  const json doc = yaml(
      "# a comment\n"
      "---\n"
      "name: O'Brien's car   # trailing comment\n"
      "plain: hello world\n"
      "single: 'it''s'\n"
      "hash: a#b\n"
      "numbers: [1, -2.5, .5, 1., 3e2, +4, .inf, -.Inf]\n"
      "empty:\n"
      "items:\n"
      "- 1\n"
      "- x: 1\n"
      "  y: [a, {k: v}]\n"
      "-\n"
      "  - nested\n"
      "flags: {on: true, off: False, none: ~}\n"
      "nested:\n"
      "    deeper:\n"
      "        key: value\n"
      "...\n");
  EXPECT_EQ(doc["name"], "O'Brien's car");
  EXPECT_EQ(doc["plain"], "hello world");
  EXPECT_EQ(doc["single"], "it's");
  EXPECT_EQ(doc["hash"], "a#b");
  const json& n = doc["numbers"];
  EXPECT_EQ(n[0], 1);
  EXPECT_EQ(n[1], -2.5);
  EXPECT_EQ(n[2], 0.5);
  EXPECT_EQ(n[3], 1.0);
  EXPECT_EQ(n[4], 300.0);
  EXPECT_EQ(n[5], 4);
  EXPECT_TRUE(std::isinf(n[6].get<double>()) && n[7].get<double>() < 0.0);
  EXPECT_TRUE(doc["empty"].is_null());
  ASSERT_EQ(doc["items"].size(), 3u);
  EXPECT_EQ(doc["items"][1]["y"][1]["k"], "v");
  EXPECT_EQ(doc["items"][2][0], "nested");
  EXPECT_EQ(doc["flags"]["on"], true);
  EXPECT_EQ(doc["flags"]["off"], false);
  EXPECT_TRUE(doc["flags"]["none"].is_null());
  EXPECT_EQ(doc["nested"]["deeper"]["key"], "value");
  EXPECT_TRUE(yaml("").is_object());
  EXPECT_EQ(yaml("%YAML:1.0\n---\na: 1\n")["a"], 1);
}

TEST(ConfigDocument, RefusesWhatItDoesNotReadNamingTheLine) {
  const struct {
    std::string text, needle;
  } cases[] = {
      {"a: 1\n  b: 2\n", "c.yaml:2: cannot parse test file: unexpected indentation"},
      {"a:\n\tb: 1\n", "c.yaml:2:"},
      {"a: [1, 2\n", "never closed"},
      {"a: 1]\n", "closes nothing"},
      {"a: \"open\n", "does not end"},
      {"a: 1\n---\nb: 2\n", "second document"},
      {"a: 1\n...\nb: 2\n", "after the document's end"},
      {"---nA: 1\n", "no document marker"},
      {"a: !!opencv-matrix\n", "tags"},
      {"a: &x 1\n", "anchors"},
      {"a: |\n  text\n", "block scalars"},
      {"just text\n", "expected 'key: value'"},
      {"a: 1\na: 2\n", "appears twice"},
      {"a: [1,,2]\n", "empty value"},
      {"a: {b 1}\n", "expected ':'"},
      {"a: \"x\" y\n", "text after a value"},
      {"a: \"\\q\"\n", "unknown escape"},
      {"a: 1\n- b\n", "list item where a key"},
      {"a: \x01\n", "control character"},
      {std::string(40, '[') + std::string(40, ']') + "\n", "deeper than 32"},
      {"a: {[x]: 1}\n", "a list or map as a key"},
      {"a: caf\xc3\n", "not UTF-8"},
  };
  for (const auto& c : cases) {
    test::expect_input_error([&] { (void)yaml(c.text); }, {c.needle});
  }
}

TEST(ConfigDocument, DeepIndentationIsRefusedNotRecursedInto) {
  std::string text;
  for (int i = 0; i < 200; ++i) text += std::string(static_cast<std::size_t>(i), ' ') + "k:\n";
  test::expect_input_error([&] { (void)yaml(text); }, {"deeper than 32"});
}

TEST(ConfigDocument, JsonFilesGoThroughTheJsonParser) {
  const auto dir = test::scratch_dir();
  test::write_file(dir / "c.json", "{\"a\": [1, 2.5], \"b\": {\"c\": \"d\"}}");
  const json doc = read_config_document(dir / "c.json", "test file");
  EXPECT_EQ(doc["a"][1], 2.5);
  EXPECT_EQ(doc["b"]["c"], "d");
  test::write_file(dir / "bad.json", "{\"a\": ");
  test::expect_input_error([&] { (void)read_config_document(dir / "bad.json", "test file"); },
                           {"bad.json", "cannot parse test file"});
  test::write_file(dir / "deep.json", std::string(100000, '['));
  test::expect_input_error([&] { (void)read_config_document(dir / "deep.json", "test file"); },
                           {"deep.json", "deeper than 32"});
}

// Inputs like the ones OpenCV's parser looped forever on, many times over: refused (ctest's
// time limit catches a hang), and a large well-formed file still reads.
TEST(ConfigDocument, LargeMalformedInputEndsQuickly) {
  std::string text = "%YAML:1.0\n";
  for (int i = 0; i < 20000; ++i) text += "---nAMR:1.0\n- a\n{ [ 'x\n";
  EXPECT_THROW((void)yaml(text), InputError);
  std::string ok;
  for (int i = 0; i < 20000; ++i) ok += "k" + std::to_string(i) + ": [1, 2, 3]\n";
  EXPECT_EQ(yaml(ok).size(), 20000u);
}

}  // namespace
}  // namespace minemap::io
