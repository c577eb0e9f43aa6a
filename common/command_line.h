// The one command-line parser of every Haze program: a table of options (--port 8080, --stats),
// each optionally also read from a HAZE_* environment variable, and positional operands.
#pragma once

#include <climits>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace haze {

// A bad command line. The message names the flag, variable or operand ("--runs: must be a
// positive integer, not 'x'"); main prints it with the usage and exits 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Stores one option's value (a switch's is ""). Throws std::invalid_argument with the reason
// alone ("must be a positive integer, not 'x'"); the parser prefixes the flag.
using Setter = std::function<void(const std::string&)>;

class CommandLine {
 public:
  explicit CommandLine(std::string program) : program_(std::move(program)) {}

  // `--flag VALUE`, `valueName` being what the usage calls VALUE. With an `env` variable, its
  // value is used when the flag is absent; the flag overrides it.
  void value(std::string flag, std::string valueName, std::string help, Setter set, std::string env = "");
  // A switch without a value: `--stats`.
  void flag(std::string flag, std::string help, bool& on);
  // Arguments that are not options fill the operands in the order they were declared.
  void operand(std::string name, std::string help, Setter set);
  void optionalOperand(std::string name, std::string help, Setter set);
  // Text printed after the table of options (help texts, too, may have more lines).
  void notes(std::string text) { notes_ = std::move(text); }

  // Environment, then flags, then operands. Returns false, having set nothing, when -h or
  // --help comes before any bad argument. Throws UsageError.
  bool parse(int argc, const char* const* argv) const;
  // parse() for main: the status to return when the program should stop now, 0 after printing
  // the usage for --help, 2 after printing the error and the usage to stderr.
  std::optional<int> parseOrStatus(int argc, const char* const* argv) const;
  // Prints "PROGRAM: message" and the usage to stderr; returns 2, the status of bad usage.
  int fail(const std::string& message) const;

  std::string usage() const;

 private:
  struct Option {
    std::string flag, valueName, env, help;  // valueName empty: a switch
    Setter set;
  };
  struct Operand {
    std::string name, help;
    Setter set;
    bool required;
  };
  const Option* find(const std::string& flag) const;

  std::string program_;
  std::vector<Option> options_;
  std::vector<Operand> operands_;
  std::string notes_;
};

// Setters for the common kinds of value.
Setter text(std::string& out);
Setter positive(int& out);
Setter positive(std::uint64_t& out, std::uint64_t scale = 1);  // the value times `scale` (MiB: 1 << 20)

// The whole of `text` as a decimal integer; std::invalid_argument says what is allowed:
// "must be an integer from 0 to 65535, not 'x'", "must be a positive integer, not '0'".
long long integer(const std::string& text, long long min, long long max);
long long positiveInteger(const std::string& text, long long max = LLONG_MAX);

}  // namespace haze
