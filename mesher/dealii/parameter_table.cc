#include "mesher/dealii/parameter_table.h"

#include "mesher/core/types.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

namespace labelmesh {

namespace {

// deal.II exceptions carry a page of context (source line, stack trace); the user needs the
// "Additional information" part, on one line.
std::string dealii_message(const std::string& what) {
  std::string text = what;
  const auto info = text.find("Additional information:");
  if (info != std::string::npos)
    text = text.substr(info + std::string("Additional information:").size());
  else if (const auto line = text.find("Line <"); line != std::string::npos)
    text = text.substr(line);
  else
    return "cannot be parsed (is every subsection closed with 'end'?)";
  for (const char* stop : {"Stacktrace:", "#0 "})
    if (const auto end = text.find(stop); end != std::string::npos)
      text = text.substr(0, end);
  std::string out;
  for (const char c : text)
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (!out.empty() && out.back() != ' ')
        out += ' ';
    } else
      out += c;
  while (!out.empty() && out.back() == ' ')
    out.pop_back();
  return out.empty() ? "cannot be parsed" : out;
}

std::string flag_of(const std::string& entry) {
  std::string flag;
  for (const char c : entry)
    flag += c == ' ' ? '-' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return flag;
}

// "[Double 0...MAX_DOUBLE (inclusive)]" -> "Double 0...MAX_DOUBLE (inclusive)".
std::string pattern_text(const dealii::Patterns::PatternBase& pattern) {
  std::string text = pattern.description(dealii::Patterns::PatternBase::Text);
  if (text.size() > 1 && text.front() == '[' && text.back() == ']')
    text = text.substr(1, text.size() - 2);
  return text;
}

} // namespace

void ParameterTable::enter_subsection(const std::string& name, const std::string& flag_prefix) {
  prm_.enter_subsection(name);
  subsections_.push_back(name);
  prefixes_.push_back(flag_prefix);
}

void ParameterTable::leave_subsection() {
  prm_.leave_subsection();
  subsections_.pop_back();
  prefixes_.pop_back();
}

std::string ParameterTable::path_of(const std::string& entry) const {
  std::string path;
  for (const auto& s : subsections_)
    path += s + "/";
  return path + entry;
}

void ParameterTable::add_entry(const std::string& entry, const std::string& default_text,
                               const dealii::Patterns::PatternBase& pattern,
                               const std::string& documentation, const std::string& flag,
                               std::function<std::string(const std::string&)> apply) {
  std::string prefix;
  for (const auto& p : prefixes_)
    prefix += p;
  Flag f;
  f.flag = "--" + (flag.empty() ? prefix + flag_of(entry) : flag);
  f.subsections = subsections_;
  f.entry = entry;
  f.documentation = documentation;
  f.is_bool = dynamic_cast<const dealii::Patterns::Bool*>(&pattern) != nullptr;
  if (find_flag(f.flag))
    throw Error("internal error: flag " + f.flag + " declared twice");
  flags_.push_back(f);
  patterns_.push_back(pattern.clone());
  defaults_.push_back(default_text);

  const std::string path = path_of(entry);
  prm_.declare_entry(entry, default_text, pattern, documentation);
  declaring_ = true;
  prm_.add_action(entry, [this, path, apply](const std::string& value) {
    applying_ = path;
    if (const std::string problem = apply(value); !problem.empty())
      throw Error(problem);
    if (!declaring_ && std::find(set_paths_.begin(), set_paths_.end(), path) == set_paths_.end())
      set_paths_.push_back(path);
  });
  declaring_ = false;
}

void ParameterTable::add_parsed(const std::string& entry, const std::string& default_text,
                                const std::string& documentation, const std::string& flag,
                                std::function<std::string(const std::string&)> parse,
                                const dealii::Patterns::PatternBase& pattern) {
  add_entry(entry, default_text, pattern, documentation, flag, std::move(parse));
}

void ParameterTable::parse_file(const std::string& filename) {
  std::ifstream in(filename);
  if (!in)
    throw Error("cannot read parameter file '" + filename + "'");
  applying_.clear();
  try {
    prm_.parse_input(in, filename);
  } catch (const Error& e) {
    throw Error("parameter file '" + filename + "': " + applying_ + ": " + e.what());
  } catch (const std::exception& e) {
    throw Error("parameter file '" + filename + "': " + dealii_message(e.what()));
  }
}

const ParameterTable::Flag* ParameterTable::find_flag(const std::string& flag) const {
  for (const auto& f : flags_)
    if (f.flag == flag)
      return &f;
  if (flag.rfind("--no-", 0) == 0)
    for (const auto& f : flags_)
      if (f.is_bool && f.flag == "--" + flag.substr(5))
        return &f;
  return nullptr;
}

void ParameterTable::set_flag(const std::string& flag, const std::string& value) {
  const Flag* f = find_flag(flag);
  if (!f)
    throw Error("unknown option '" + flag + "' (see labelmesh --help)");
  const auto& pattern = *patterns_[std::size_t(f - flags_.data())];
  const bool negated = f->flag != flag;
  if (negated && value != "true")
    throw Error(flag + " takes no value");
  const std::string text = negated ? "false" : value;
  if (!pattern.match(text))
    throw Error(flag + " expects " + pattern_text(pattern) + ", got '" + text + "'");
  for (const auto& s : f->subsections)
    prm_.enter_subsection(s);
  const auto leave = [&] {
    for (std::size_t i = 0; i < f->subsections.size(); ++i)
      prm_.leave_subsection();
  };
  try {
    prm_.set(f->entry, text);
  } catch (const Error& e) {
    leave();
    throw Error(flag + ": " + e.what());
  } catch (...) {
    leave();
    throw;
  }
  leave();
}

bool ParameterTable::was_set(const std::string& path) const {
  return std::find(set_paths_.begin(), set_paths_.end(), path) != set_paths_.end();
}

void ParameterTable::print_parameters(std::ostream& out) const {
  prm_.print_parameters(
      out, dealii::ParameterHandler::OutputStyle(dealii::ParameterHandler::PRM |
                                                 dealii::ParameterHandler::KeepDeclarationOrder));
}

std::string ParameterTable::flag_help() const {
  std::ostringstream out;
  std::vector<std::string> section;
  for (std::size_t i = 0; i < flags_.size(); ++i) {
    const Flag& f = flags_[i];
    if (f.subsections != section) {
      section = f.subsections;
      std::string title;
      for (const auto& s : section)
        title += (title.empty() ? "" : " / ") + s;
      out << "\n" << title << " (.prm subsection \"" << title << "\"):\n";
    }
    std::string head = "  " + f.flag + (f.is_bool ? "" : " " + std::string("X"));
    std::string text = f.documentation;
    const std::string& d = defaults_[i];
    text += " [" + f.entry + (d.empty() ? "" : "; default " + d) + "]";
    // Wrap the text at 100 columns, indented at column 30.
    std::istringstream words(text);
    std::string word, line = head.size() < 29 ? head + std::string(30 - head.size(), ' ') : head;
    bool fresh = head.size() < 29;
    if (!fresh) {
      out << line << "\n";
      line = std::string(30, ' ');
      fresh = true;
    }
    while (words >> word) {
      if (!fresh && line.size() + 1 + word.size() > 100) {
        out << line << "\n";
        line = std::string(30, ' ');
        fresh = true;
      }
      line += (fresh ? "" : " ") + word;
      fresh = false;
    }
    out << line << "\n";
  }
  return out.str();
}

} // namespace labelmesh
