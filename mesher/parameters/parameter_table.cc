#include "mesher/parameters/parameter_table.h"

#include "mesher/core/text_lists.h"
#include "mesher/core/types.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace labelmesh {

namespace {

std::string flag_of(const std::string& entry) {
  std::string flag;
  for (const char c : entry)
    flag += c == ' ' ? '-' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return flag;
}

bool starts_with(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

// deal.II 9.4's Utilities::break_text_into_lines at blanks: a text shorter than width is one
// line; a longer one breaks at the last blank at or before width (or the first after it).
std::vector<std::string> break_into_lines(std::string text, std::size_t width) {
  std::vector<std::string> lines;
  const auto drop_trailing = [](std::string& s) {
    while (!s.empty() && s.back() == ' ')
      s.pop_back();
  };
  drop_trailing(text);
  while (!text.empty()) {
    while (!text.empty() && text.front() == ' ')
      text.erase(0, 1);
    if (text.size() < width) {
      drop_trailing(text);
      lines.push_back(text);
      break;
    }
    std::size_t location = std::min(width, text.size() - 1);
    while (location > 0 && text[location] != ' ')
      --location;
    if (location == 0)
      for (location = std::min(width, text.size() - 1);
           location < text.size() && text[location] != ' '; ++location) {
      }
    std::string line = text.substr(0, location);
    drop_trailing(line);
    lines.push_back(line);
    text.erase(0, location);
  }
  return lines;
}

std::string path_text(const std::vector<std::string>& subsections, const std::string& entry) {
  std::string path;
  for (const auto& s : subsections)
    path += s + "/";
  return path + entry;
}

// "Mesh" or "Hex improvement/Sub".
std::string section_text(const std::vector<std::string>& subsections) {
  const std::string path = path_text(subsections, "");
  return path.empty() ? path : path.substr(0, path.size() - 1);
}

void print_section(const ParameterTable::Section& section,
                   const std::vector<ParameterTable::Entry>& entries, std::size_t level,
                   std::ostream& out) {
  const std::string indent(2 * level, ' ');
  std::size_t longest_name = 0, longest_value = 0;
  for (const std::size_t i : section.entries) {
    longest_name = std::max(longest_name, entries[i].name.size());
    longest_value = std::max(longest_value, entries[i].value_text.size());
  }
  bool first = true;
  for (const std::size_t i : section.entries) {
    const auto& e = entries[i];
    if (!e.documentation.empty()) {
      if (!first)
        out << '\n';
      first = false;
      for (const auto& line : break_into_lines(e.documentation, 78 - 2 * level - 2))
        out << indent << "# " << line << '\n';
    }
    out << indent << "set " << e.name << std::string(longest_name - e.name.size() + 1, ' ') << "= "
        << e.value_text;
    if (e.value_text != e.default_text)
      out << std::string(longest_value - e.value_text.size() + 1, ' ')
          << "# default: " << e.default_text;
    out << '\n';
  }
  if (!section.entries.empty() && !section.subsections.empty())
    out << "\n\n";
  for (const auto& sub : section.subsections) {
    out << indent << "subsection " << sub->name << '\n';
    print_section(*sub, entries, level + 1, out);
    out << indent << "end" << '\n' << '\n';
    if (level == 0)
      out << '\n';
  }
}

} // namespace

ParameterTable::ParameterTable() {
  open_.push_back(&root_);
}

void ParameterTable::enter_subsection(const std::string& name, const std::string& flag_prefix) {
  Section* parent = open_.back();
  Section* section = nullptr;
  for (const auto& sub : parent->subsections)
    if (sub->name == name)
      section = sub.get();
  if (!section) {
    parent->subsections.push_back(std::make_unique<Section>());
    section = parent->subsections.back().get();
    section->name = name;
  }
  open_.push_back(section);
  subsections_.push_back(name);
  prefixes_.push_back(flag_prefix);
}

void ParameterTable::leave_subsection() {
  open_.pop_back();
  subsections_.pop_back();
  prefixes_.pop_back();
}

void ParameterTable::add_entry(const std::string& entry, const std::string& default_text,
                               const ParameterPattern& pattern, const std::string& documentation,
                               const std::string& flag,
                               std::function<std::string(const std::string&)> apply) {
  std::string prefix;
  for (const auto& p : prefixes_)
    prefix += p;
  const std::string flag_text = "--" + (flag.empty() ? prefix + flag_of(entry) : flag);
  if (find_flag(flag_text))
    throw Error("internal error: flag " + flag_text + " declared twice");
  if (find_entry(subsections_, entry) >= 0)
    throw Error("internal error: entry " + path_text(subsections_, entry) + " declared twice");
  if (!pattern.match(default_text))
    throw Error("internal error: the default of " + path_text(subsections_, entry) + ", '" +
                default_text + "', is not " + pattern.description());
  entries_.push_back({subsections_, entry, flag_text, documentation, default_text, default_text,
                      pattern, std::move(apply), false});
  open_.back()->entries.push_back(entries_.size() - 1);
  // As deal.II's add_action: the action sees the default once, when it is declared.
  this->apply(entries_.size() - 1, default_text, false);
}

void ParameterTable::add_parsed(const std::string& entry, const std::string& default_text,
                                const std::string& documentation, const std::string& flag,
                                std::function<std::string(const std::string&)> parse,
                                const ParameterPattern& pattern) {
  add_entry(entry, default_text, pattern, documentation, flag, std::move(parse));
}

void ParameterTable::apply(std::size_t i, const std::string& text, bool mark) {
  Entry& e = entries_[i];
  if (!e.pattern.match(text))
    throw Error("'" + text + "' is not " + e.pattern.description());
  if (const std::string problem = e.apply(text); !problem.empty())
    throw Error(problem);
  e.value_text = text;
  e.set = e.set || mark;
}

const ParameterTable::Section*
ParameterTable::find_section(const std::vector<std::string>& path) const {
  const Section* section = &root_;
  for (const auto& name : path) {
    const Section* next = nullptr;
    for (const auto& sub : section->subsections)
      if (sub->name == name)
        next = sub.get();
    if (!next)
      return nullptr;
    section = next;
  }
  return section;
}

long ParameterTable::find_entry(const std::vector<std::string>& path,
                                const std::string& name) const {
  if (const Section* section = find_section(path))
    for (const std::size_t i : section->entries)
      if (entries_[i].name == name)
        return long(i);
  return -1;
}

void ParameterTable::parse_file(const std::string& filename) {
  std::ifstream in(filename);
  if (!in)
    throw Error("cannot read parameter file '" + filename + "'");
  parse_stream(in, filename, 0);
}

// deal.II's ParameterHandler::parse_input: lines trimmed, '\' at the end joins the next line,
// then per logical line a comment from '#' on is dropped and the rest is subsection NAME, end,
// set NAME = VALUE or include FILE (lower or upper case keywords). Subsections must be declared
// and closed in the file that opened them.
void ParameterTable::parse_stream(std::istream& in, const std::string& filename, int depth) {
  if (depth > 32)
    throw Error("parameter file '" + filename + "': includes nested more than 32 deep");
  std::vector<std::string> path;
  std::string raw, logical;
  unsigned int line_number = 0, logical_number = 0;
  bool continued = false;
  const auto fail = [&](const std::string& what) {
    throw Error("parameter file '" + filename + "', line " + std::to_string(logical_number) + ": " +
                what);
  };
  const auto scan = [&](std::string line) {
    const std::string original = line;
    if (const auto comment = line.find('#'); comment != std::string::npos)
      line.erase(comment);
    std::replace(line.begin(), line.end(), '\t', ' ');
    line = trim_blanks(line);
    if (line.empty())
      return;
    if (starts_with(line, "subsection ") || starts_with(line, "SUBSECTION ")) {
      path.push_back(trim_blanks(line.substr(11)));
      if (!find_section(path))
        fail("no subsection '" + section_text(path) + "' is declared");
    } else if (starts_with(line, "end") || starts_with(line, "END")) {
      if (!trim_blanks(line.substr(3)).empty())
        fail("nothing may follow 'end'");
      if (path.empty())
        fail("'end' without a subsection to leave");
      path.pop_back();
    } else if (starts_with(line, "set ") || starts_with(line, "SET ")) {
      const auto equals = line.find('=');
      if (equals == std::string::npos)
        fail("'set' without '='");
      const std::string name = trim_blanks(line.substr(4, equals - 4));
      const std::string value = trim_blanks(line.substr(equals + 1));
      const long i = find_entry(path, name);
      if (i < 0)
        fail("no entry '" + name + "' in " +
             (path.empty() ? std::string("the top level")
                           : "subsection '" + section_text(path) + "'"));
      try {
        apply(std::size_t(i), value);
      } catch (const Error& e) {
        fail(path_text(path, name) + ": " + e.what());
      }
    } else if (starts_with(line, "include ") || starts_with(line, "INCLUDE ")) {
      const std::string included = trim_blanks(line.substr(8));
      if (included.empty())
        fail("'include' without a file");
      std::ifstream file(included);
      if (!file)
        fail("cannot read included file '" + included + "'");
      parse_stream(file, included, depth + 1);
    } else {
      fail("'" + original + "' is none of set, subsection, end, include (is a 'set' missing?)");
    }
  };
  while (std::getline(in, raw)) {
    ++line_number;
    if (!continued)
      logical_number = line_number;
    std::string line = trim_blanks(raw);
    if (!line.empty() && line.back() == '\\') {
      line.pop_back();
      logical = continued ? logical + line : line;
      continued = true;
      continue;
    }
    logical = continued ? logical + line : line;
    continued = false;
    scan(logical);
  }
  if (continued)
    scan(logical);
  if (!path.empty())
    throw Error("parameter file '" + filename + "': subsection '" + path.back() +
                "' is not closed with 'end'");
}

const ParameterTable::Entry* ParameterTable::find_flag(const std::string& flag) const {
  for (const auto& e : entries_)
    if (e.flag == flag)
      return &e;
  if (flag.rfind("--no-", 0) == 0)
    for (const auto& e : entries_)
      if (e.is_bool() && e.flag == "--" + flag.substr(5))
        return &e;
  return nullptr;
}

void ParameterTable::set_flag(const std::string& flag, const std::string& value) {
  const Entry* e = find_flag(flag);
  if (!e)
    throw Error("unknown option '" + flag + "' (see labelmesh --help)");
  const bool negated = e->flag != flag;
  if (negated && value != "true")
    throw Error(flag + " takes no value");
  const std::string text = negated ? "false" : value;
  if (!e->pattern.match(text))
    throw Error(flag + " expects " + e->pattern.description() + ", got '" + text + "'");
  try {
    apply(std::size_t(e - entries_.data()), text);
  } catch (const Error& error) {
    throw Error(flag + ": " + error.what());
  }
}

bool ParameterTable::was_set(const std::string& path) const {
  for (const auto& e : entries_)
    if (e.set && path_text(e.subsections, e.name) == path)
      return true;
  return false;
}

void ParameterTable::print_parameters(std::ostream& out) const {
  out << "# Listing of Parameters\n# ---------------------\n";
  print_section(root_, entries_, 0, out);
}

std::string ParameterTable::flag_help() const {
  std::ostringstream out;
  std::vector<std::string> section;
  for (const Entry& e : entries_) {
    if (e.subsections != section) {
      section = e.subsections;
      std::string title;
      for (const auto& s : section)
        title += (title.empty() ? "" : " / ") + s;
      out << "\n" << title << " (.prm subsection \"" << title << "\"):\n";
    }
    std::string head = "  " + e.flag + (e.is_bool() ? "" : " " + std::string("X"));
    std::string text = e.documentation;
    const std::string& d = e.default_text;
    text += " [" + e.name + (d.empty() ? "" : "; default " + d) + "]";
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
