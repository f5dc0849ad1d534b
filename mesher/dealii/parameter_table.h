// One table of every option a user may tune: deal.II ParameterHandler entries bound to the fields
// of the parameter structs (ParameterHandler::add_parameter), each with its command-line flag.
// The .prm file, the flags, `--help` and `--print-parameters` all come from it, so an option is
// declared once, with its default taken from the struct it sets.
//
// Flags: every entry has one (--size for "Mesh/Size"). A Boolean flag may stand alone (true) or
// take true / false; --no-FLAG sets it false.
#pragma once

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/patterns.h>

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
  struct Flag {
    std::string flag; // "--size"
    std::vector<std::string> subsections;
    std::string entry;
    std::string documentation;
    bool is_bool = false;
  };

  // A table with its own ParameterHandler, or one that declares into prm (which must outlive it),
  // next to entries declared there the classic deal.II way.
  ParameterTable() : prm_(own_) {}
  explicit ParameterTable(dealii::ParameterHandler& prm) : prm_(prm) {}
  ParameterTable(const ParameterTable&) = delete;
  ParameterTable& operator=(const ParameterTable&) = delete;

  // Entries added between enter_subsection and leave_subsection go into that subsection. The
  // flags of entries in a subsection entered with a flag prefix start with it ("hex-").
  void enter_subsection(const std::string& name, const std::string& flag_prefix = "");
  void leave_subsection();

  // An entry bound to field: its default is field's current value, its pattern deal.II's for T
  // unless given, and check (if any) returns what is wrong with a value ("" if nothing). flag ""
  // is the entry's name in lower case with '-' for spaces, after the subsection's prefix.
  template <class T>
  void add(const std::string& entry, T& field, const std::string& documentation,
           const std::string& flag = "", const dealii::Patterns::PatternBase* pattern = nullptr,
           typename Identity<std::function<std::string(const T&)>>::type check = {}) {
    std::unique_ptr<dealii::Patterns::PatternBase> own =
        pattern ? pattern->clone() : dealii::Patterns::Tools::Convert<T>::to_pattern();
    const std::string text = dealii::Patterns::Tools::Convert<T>::to_string(field, *own);
    const std::shared_ptr<dealii::Patterns::PatternBase> shared = own->clone();
    add_entry(entry, text, *own, documentation, flag,
              [&field, check, shared](const std::string& value) {
                const T parsed = dealii::Patterns::Tools::Convert<T>::to_value(value, *shared);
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
                  const dealii::Patterns::PatternBase& pattern = dealii::Patterns::Anything());

  // Reads a .prm file into the fields (throws Error with one line naming the file and entry).
  void parse_file(const std::string& filename);
  // Sets the entry of flag ("--size") from a value (throws Error naming the flag).
  void set_flag(const std::string& flag, const std::string& value);
  // The entry a flag sets, nullptr if it is none ("--no-X" gives X's entry).
  const Flag* find_flag(const std::string& flag) const;
  // Whether the entry (subsections "/" entry: "Mesh/Size") was set by the file or a flag.
  bool was_set(const std::string& path) const;

  const std::vector<Flag>& flags() const { return flags_; }
  // The full .prm file of the current values (the defaults, before anything was parsed).
  void print_parameters(std::ostream& out) const;
  // One block per subsection: each flag, its default and its documentation.
  std::string flag_help() const;

private:
  void add_entry(const std::string& entry, const std::string& default_text,
                 const dealii::Patterns::PatternBase& pattern, const std::string& documentation,
                 const std::string& flag, std::function<std::string(const std::string&)> apply);
  std::string path_of(const std::string& entry) const;

  dealii::ParameterHandler own_;
  dealii::ParameterHandler& prm_;
  std::vector<std::string> subsections_, prefixes_;
  std::vector<Flag> flags_;
  std::vector<std::shared_ptr<dealii::Patterns::PatternBase>> patterns_; // per flag
  std::vector<std::string> defaults_;                                    // per flag
  std::vector<std::string> set_paths_;
  bool declaring_ = false;
  std::string applying_; // the entry whose action runs
};

} // namespace labelmesh
