// The shared command-line parser (common/command_line.h): values, switches, HAZE_* variables,
// operands, and refusals that name the flag.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <vector>

#include "command_line.h"

namespace haze {
namespace {

// A program with every kind of option: haze-bench's and haze-server's shapes in one.
struct Program {
  std::string file, host = "127.0.0.1", out, extra;
  int runs = 5;
  std::uint64_t bytes = 0;
  bool stats = false;
  CommandLine options{"haze-test"};

  Program(const Program&) = delete;  // the setters point into this object
  Program() {
    options.operand("FILE", "the input", text(file));
    options.optionalOperand("EXTRA", "a second operand", text(extra));
    options.value("--host", "ADDRESS", "address (default 127.0.0.1)", text(host), "HAZE_TEST_HOST");
    options.value("--runs", "N", "runs (default 5)", positive(runs), "HAZE_TEST_RUNS");
    options.value("--max-mb", "MB", "a cap", positive(bytes, 1ull << 20));
    options.value("-o", "OUT", "the output", text(out));
    options.flag("--stats", "print statistics", stats);
  }

  // parse() on {"haze-test", args...}.
  bool parse(std::vector<const char*> args) {
    args.insert(args.begin(), "haze-test");
    return options.parse(int(args.size()), args.data());
  }
};

// The message of the UsageError that parsing `args` throws; empty when it parses.
std::string refusal(std::vector<const char*> args) {
  try {
    Program().parse(std::move(args));
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

class CommandLineTest : public testing::Test {
 protected:
  void SetUp() override { clearEnvironment(); }
  void TearDown() override { clearEnvironment(); }
  static void clearEnvironment() {
    ::unsetenv("HAZE_TEST_HOST");
    ::unsetenv("HAZE_TEST_RUNS");
  }
};

TEST_F(CommandLineTest, ValuesSwitchesAndOperandsAnywhere) {
  Program p;
  ASSERT_TRUE(p.parse({"--runs", "9", "in.json", "--stats", "-o", "out.png", "--host", "0.0.0.0", "--max-mb", "3"}));
  EXPECT_EQ(p.file, "in.json");
  EXPECT_EQ(p.extra, "");
  EXPECT_EQ(p.runs, 9);
  EXPECT_TRUE(p.stats);
  EXPECT_EQ(p.out, "out.png");
  EXPECT_EQ(p.host, "0.0.0.0");
  EXPECT_EQ(p.bytes, 3ull << 20);
}

TEST_F(CommandLineTest, DefaultsStayWhenNothingIsGiven) {
  Program p;
  ASSERT_TRUE(p.parse({"in.json"}));
  EXPECT_EQ(p.host, "127.0.0.1");
  EXPECT_EQ(p.runs, 5);
  EXPECT_FALSE(p.stats);
}

TEST_F(CommandLineTest, OperandsFillInOrderAndTheLastFlagWins) {
  Program p;
  ASSERT_TRUE(p.parse({"a", "--runs", "2", "b", "--runs", "3"}));
  EXPECT_EQ(p.file, "a");
  EXPECT_EQ(p.extra, "b");
  EXPECT_EQ(p.runs, 3);
  Program dash;
  ASSERT_TRUE(dash.parse({"-"}));  // "-" alone is a file name, not an option
  EXPECT_EQ(dash.file, "-");
}

TEST_F(CommandLineTest, EnvironmentIsTheFallbackAndTheFlagOverridesIt) {
  ::setenv("HAZE_TEST_HOST", "10.0.0.1", 1);
  ::setenv("HAZE_TEST_RUNS", "7", 1);
  Program fromEnvironment;
  ASSERT_TRUE(fromEnvironment.parse({"in.json"}));
  EXPECT_EQ(fromEnvironment.host, "10.0.0.1");
  EXPECT_EQ(fromEnvironment.runs, 7);

  Program flagged;
  ASSERT_TRUE(flagged.parse({"in.json", "--host", "::1", "--runs", "2"}));
  EXPECT_EQ(flagged.host, "::1");
  EXPECT_EQ(flagged.runs, 2);

  // A bad variable is named; a flag given instead means it is not read at all.
  ::setenv("HAZE_TEST_RUNS", "many", 1);
  EXPECT_EQ(refusal({"in.json"}), "HAZE_TEST_RUNS: must be a positive integer, not 'many'");
  EXPECT_EQ(refusal({"in.json", "--runs", "4"}), "");
}

TEST_F(CommandLineTest, HelpStopsBeforeAnythingIsSet) {
  Program p;
  EXPECT_FALSE(p.parse({"--runs", "9", "--help", "--bogus"}));
  EXPECT_EQ(p.runs, 5);
  EXPECT_FALSE(Program().parse({"-h"}));
  Program token;  // a value that looks like --help is still the value
  ASSERT_TRUE(token.parse({"in.json", "-o", "--help"}));
  EXPECT_EQ(token.out, "--help");
}

TEST_F(CommandLineTest, RefusalsNameTheFlag) {
  EXPECT_EQ(refusal({"in.json", "--foo"}), "unknown option '--foo'");
  EXPECT_EQ(refusal({"in.json", "-x"}), "unknown option '-x'");
  EXPECT_EQ(refusal({"in.json", "--host"}), "--host: needs a value");
  EXPECT_EQ(refusal({}), "missing FILE");
  EXPECT_EQ(refusal({"--stats"}), "missing FILE");
  EXPECT_EQ(refusal({"a", "b", "c"}), "unexpected argument 'c'");
}

TEST_F(CommandLineTest, NumbersAreCheckedTheSameWayEverywhere) {
  EXPECT_EQ(refusal({"in.json", "--runs", "x"}), "--runs: must be a positive integer, not 'x'");
  EXPECT_EQ(refusal({"in.json", "--runs", "0"}), "--runs: must be a positive integer, not '0'");
  EXPECT_EQ(refusal({"in.json", "--runs", "-3"}), "--runs: must be a positive integer, not '-3'");
  EXPECT_EQ(refusal({"in.json", "--runs", "3x"}), "--runs: must be a positive integer, not '3x'");
  EXPECT_EQ(refusal({"in.json", "--runs", " 3"}), "--runs: must be a positive integer, not ' 3'");
  EXPECT_EQ(refusal({"in.json", "--runs", ""}), "--runs: must be a positive integer, not ''");
  EXPECT_EQ(refusal({"in.json", "--runs", "2147483648"}), "--runs: must be at most 2147483647, not '2147483648'");
  EXPECT_EQ(refusal({"in.json", "--runs", "99999999999999999999"}),
            "--runs: must be at most 2147483647, not '99999999999999999999'");
  // A cap in MiB cannot overflow its bytes.
  EXPECT_EQ(refusal({"in.json", "--max-mb", "17592186044416"}),
            "--max-mb: must be at most 17592186044415, not '17592186044416'");

  EXPECT_EQ(integer("0", 0, 65535), 0);
  EXPECT_EQ(integer("-7", -10, 10), -7);
  EXPECT_THROW(integer("65536", 0, 65535), std::invalid_argument);
  try {
    integer("port", 0, 65535);
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "must be an integer from 0 to 65535, not 'port'");
  }
}

TEST_F(CommandLineTest, UsageListsOperandsOptionsAndVariables) {
  Program p;
  p.options.notes("see docs/\n");
  const std::string usage = p.options.usage();
  EXPECT_EQ(usage.rfind("usage: haze-test [options] FILE [EXTRA]\n", 0), 0u) << usage;
  EXPECT_NE(usage.find("  FILE            the input\n"), std::string::npos) << usage;
  EXPECT_NE(usage.find("  --runs N        runs (default 5) [$HAZE_TEST_RUNS]\n"), std::string::npos) << usage;
  EXPECT_NE(usage.find("  --stats         print statistics\n"), std::string::npos) << usage;
  EXPECT_NE(usage.find("  -h, --help      print this help\nsee docs/\n"), std::string::npos) << usage;
}

TEST_F(CommandLineTest, MainGetsTheExitStatus) {
  Program p;
  std::vector<const char*> help = {"haze-test", "--help"}, bad = {"haze-test", "a", "--runs", "x"};
  std::vector<const char*> good = {"haze-test", "a"};
  testing::internal::CaptureStdout();
  EXPECT_EQ(p.options.parseOrStatus(int(help.size()), help.data()), 0);
  EXPECT_EQ(testing::internal::GetCapturedStdout(), p.options.usage());
  testing::internal::CaptureStderr();
  EXPECT_EQ(p.options.parseOrStatus(int(bad.size()), bad.data()), 2);
  EXPECT_EQ(testing::internal::GetCapturedStderr(),
            "haze-test: --runs: must be a positive integer, not 'x'\n" + p.options.usage());
  EXPECT_EQ(p.options.parseOrStatus(int(good.size()), good.data()), std::nullopt);
}

}  // namespace
}  // namespace haze
