// One table of every option a user may tune: entries bound to the fields of the parameter structs,
// each with its command-line flag. The .prm file, the flags, `--help` and `--print-parameters` all
// come from it, so an option is declared once, with its default taken from the struct it sets.
//
// The .prm syntax and its printed form are deal.II's ParameterHandler's (subsection / set / end /
// include, '#' comments, '\' continuations), read and written here so that the command-line tool
// need not load deal.II; a deal.II program declares the same entries in its own ParameterHandler
// with declare_parameter_table (mesher/dealii/declare_parameter_table.h).
//
// Flags: every entry has one (--size for "Mesh/Size"). A Boolean flag may stand alone (true) or
// take true / false; --no-FLAG sets it false.
#pragma once

#include "mesher/parameters/parameter_pattern.h"

#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

namespace labelmesh {

class ParameterTable {
  // Keeps check out of the deduction of T, so that a plain lambda can be passed.
  template <class U>
  struct Identity {
    using type = U;
  };

public:
  // One declared entry: where it is, its flag, what it takes, and what setting it does.
  struct Entry {
    std::vector<std::string> subsections;
    std::string name;
    std::string flag; // "--size"
    std::string documentation, default_text, value_text;
    ParameterPattern pattern;
    // Returns what is wrong with a value ("" if nothing): it sets the fields.
    std::function<std::string(const std::string&)> apply;
    bool set = false; // by the file or a flag

    bool is_bool() const { return pattern.kind() == ParameterPattern::Kind::boolean; }
  };

  // A subsection: its entries (indices into entries()) and its subsections, in the order they
  // were first declared.
  struct Section {
    std::string name;
    std::vector<std::size_t> entries;
    std::vector<std::unique_ptr<Section>> subsections;
  };

  ParameterTable();
  ParameterTable(const ParameterTable&) = delete;
  ParameterTable& operator=(const ParameterTable&) = delete;

  // Entries added between enter_subsection and leave_subsection go into that subsection. The
  // flags of entries in a subsection entered with a flag prefix start with it ("hex-").
  void enter_subsection(const std::string& name, const std::string& flag_prefix = "");
  void leave_subsection();

  // An entry bound to field: its default is field's current value, its pattern the one of T
  // (ParameterValue) unless given, and check (if any) returns what is wrong with a value ("" if
  // nothing). flag "" is the entry's name in lower case with '-' for spaces, after the
  // subsection's prefix.
  template <class T>
  void add(const std::string& entry, T& field, const std::string& documentation,
           const std::string& flag = "", const ParameterPattern* pattern = nullptr,
           typename Identity<std::function<std::string(const T&)>>::type check = {}) {
    add_entry(entry, ParameterValue<T>::to_string(field),
              pattern ? *pattern : ParameterValue<T>::pattern(), documentation, flag,
              [&field, check](const std::string& value) {
                const T parsed = ParameterValue<T>::to_value(value);
                if (check)
                  if (const std::string problem = check(parsed); !problem.empty())
                    return problem;
                field = parsed;
                return std::string();
              });
  }

  // An entry whose text parse turns into fields: it returns what is wrong with the text ("" if
  // nothing). default_text is what the .prm shows.
  void add_parsed(const std::string& entry, const std::string& default_text,
                  const std::string& documentation, const std::string& flag,
                  std::function<std::string(const std::string&)> parse,
                  const ParameterPattern& pattern = ParameterPattern::anything());

  // Reads a .prm file into the fields (throws Error with one line naming the file and entry).
  void parse_file(const std::string& filename);
  // Sets the entry of flag ("--size") from a value (throws Error naming the flag).
  void set_flag(const std::string& flag, const std::string& value);
  // Sets entry i from text that matches its pattern; throws Error with what is wrong. mark: it
  // counts as set (was_set).
  void apply(std::size_t i, const std::string& text, bool mark = true);
  // The entry a flag sets, nullptr if it is none ("--no-X" gives X's entry).
  const Entry* find_flag(const std::string& flag) const;
  // Whether the entry (subsections "/" entry: "Mesh/Size") was set by the file or a flag.
  bool was_set(const std::string& path) const;

  const std::vector<Entry>& entries() const { return entries_; }
  const Section& root() const { return root_; }
  // The full .prm file of the current values, as deal.II prints it (PRM, in declaration order).
  void print_parameters(std::ostream& out) const;
  // One block per subsection: each flag, its default and its documentation.
  std::string flag_help() const;

private:
  void add_entry(const std::string& entry, const std::string& default_text,
                 const ParameterPattern& pattern, const std::string& documentation,
                 const std::string& flag, std::function<std::string(const std::string&)> apply);
  // The entry called name in the subsection at path, or -1.
  long find_entry(const std::vector<std::string>& path, const std::string& name) const;
  const Section* find_section(const std::vector<std::string>& path) const;
  void parse_stream(std::istream& in, const std::string& filename, int depth);

  Section root_;
  std::vector<Section*> open_; // the subsections entered, innermost last (root first)
  std::vector<std::string> subsections_, prefixes_;
  std::vector<Entry> entries_;
};

} // namespace labelmesh
