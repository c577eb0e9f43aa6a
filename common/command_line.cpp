// The table-driven command-line parser; see command_line.h.
#include "command_line.h"

#include <algorithm>
#include <charconv>
#include <climits>
#include <cstdlib>
#include <iostream>
#include <utility>

namespace haze {
namespace {

enum class Parsed { Ok, NotInteger, TooLarge };

// The whole of `text` as a decimal integer: no spaces, no '+', no trailing characters.
Parsed parseInteger(const std::string& text, long long& n) {
  const char* end = text.data() + text.size();
  auto [stop, error] = std::from_chars(text.data(), end, n);
  if (error == std::errc::result_out_of_range && stop == end)
    return text[0] == '-' ? Parsed::NotInteger : Parsed::TooLarge;
  return error == std::errc() && stop == end ? Parsed::Ok : Parsed::NotInteger;
}

}  // namespace

long long integer(const std::string& text, long long min, long long max) {
  long long n = 0;
  if (parseInteger(text, n) != Parsed::Ok || n < min || n > max)
    throw std::invalid_argument("must be an integer from " + std::to_string(min) + " to " + std::to_string(max) +
                                ", not '" + text + "'");
  return n;
}

long long positiveInteger(const std::string& text, long long max) {
  long long n = 0;
  const Parsed parsed = parseInteger(text, n);
  if (parsed == Parsed::NotInteger || (parsed == Parsed::Ok && n <= 0))
    throw std::invalid_argument("must be a positive integer, not '" + text + "'");
  if (parsed == Parsed::TooLarge || n > max)
    throw std::invalid_argument("must be at most " + std::to_string(max) + ", not '" + text + "'");
  return n;
}

Setter text(std::string& out) {
  return [&out](const std::string& value) { out = value; };
}

Setter positive(int& out) {
  return [&out](const std::string& value) { out = int(positiveInteger(value, INT_MAX)); };
}

Setter positive(std::uint64_t& out, std::uint64_t scale) {
  const long long max = (long long)std::min<std::uint64_t>(LLONG_MAX, UINT64_MAX / scale);
  return [&out, scale, max](const std::string& value) { out = std::uint64_t(positiveInteger(value, max)) * scale; };
}

void CommandLine::value(std::string flag, std::string valueName, std::string help, Setter set, std::string env) {
  options_.push_back({std::move(flag), std::move(valueName), std::move(env), std::move(help), std::move(set)});
}

void CommandLine::flag(std::string flag, std::string help, bool& on) {
  options_.push_back({std::move(flag), "", "", std::move(help), [&on](const std::string&) { on = true; }});
}

void CommandLine::operand(std::string name, std::string help, Setter set) {
  operands_.push_back({std::move(name), std::move(help), std::move(set), true});
}

void CommandLine::optionalOperand(std::string name, std::string help, Setter set) {
  operands_.push_back({std::move(name), std::move(help), std::move(set), false});
}

const CommandLine::Option* CommandLine::find(const std::string& flag) const {
  for (const Option& o : options_)
    if (o.flag == flag) return &o;
  return nullptr;
}

bool CommandLine::parse(int argc, const char* const* argv) const {
  // 1. Split the arguments into options with their values and operands; nothing is set yet.
  std::vector<std::pair<const Option*, std::string>> given;
  std::vector<std::string> operands;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") return false;
    if (arg.size() < 2 || arg[0] != '-') {  // "-" alone is an operand (a file name)
      operands.push_back(arg);
      continue;
    }
    const Option* option = find(arg);
    if (!option) throw UsageError("unknown option '" + arg + "'");
    if (option->valueName.empty()) given.emplace_back(option, "");
    else if (i + 1 < argc) given.emplace_back(option, argv[++i]);
    else throw UsageError(arg + ": needs a value");
  }
  if (operands.size() > operands_.size()) throw UsageError("unexpected argument '" + operands[operands_.size()] + "'");
  for (std::size_t k = operands.size(); k < operands_.size(); ++k)
    if (operands_[k].required) throw UsageError("missing " + operands_[k].name);

  // 2. Set: environment variables of the options not given, then the flags in their order,
  // then the operands. A refused value is named by where it came from.
  auto set = [](const std::string& source, const Setter& setter, const std::string& value) {
    try {
      setter(value);
    } catch (const std::invalid_argument& e) {
      throw UsageError(source + ": " + e.what());
    }
  };
  for (const Option& o : options_) {
    const bool flagged = std::any_of(given.begin(), given.end(), [&](const auto& g) { return g.first == &o; });
    const char* value = o.env.empty() || flagged ? nullptr : std::getenv(o.env.c_str());
    if (value) set(o.env, o.set, value);
  }
  for (const auto& [option, value] : given) set(option->flag, option->set, value);
  for (std::size_t k = 0; k < operands.size(); ++k) set(operands_[k].name, operands_[k].set, operands[k]);
  return true;
}

std::optional<int> CommandLine::parseOrStatus(int argc, const char* const* argv) const {
  try {
    if (parse(argc, argv)) return std::nullopt;
    std::cout << usage();
    return 0;
  } catch (const UsageError& e) {
    return fail(e.what());
  }
}

int CommandLine::fail(const std::string& message) const {
  std::cerr << program_ << ": " << message << "\n" << usage();
  return 2;
}

std::string CommandLine::usage() const {
  std::string text = "usage: " + program_ + " [options]";
  for (const Operand& o : operands_) text += o.required ? " " + o.name : " [" + o.name + "]";
  text += "\n";

  // One row per operand and option: the name in a column as wide as the widest, then the help,
  // its further lines indented to the same column.
  std::vector<std::pair<std::string, std::string>> rows;
  for (const Operand& o : operands_) rows.emplace_back(o.name, o.help);
  for (const Option& o : options_)
    rows.emplace_back(o.valueName.empty() ? o.flag : o.flag + " " + o.valueName,
                      o.env.empty() ? o.help : o.help + " [$" + o.env + "]");
  rows.emplace_back("-h, --help", "print this help");
  std::size_t width = 0;
  for (const auto& row : rows) width = std::max(width, row.first.size());
  const std::string indent(2 + width + 2, ' ');
  for (const auto& [name, help] : rows) {
    text += "  " + name + std::string(width - name.size() + 2, ' ');
    for (char c : help) text += c == '\n' ? "\n" + indent : std::string(1, c);
    text += "\n";
  }
  return text + notes_;
}

}  // namespace haze
