#include "mesher/cli/distinct_files.h"

#include "mesher/core/types.h"

#include <filesystem>
#include <optional>
#include <regex>

#include <sys/stat.h>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

struct Identity {
  std::string role;
  std::string given;
  std::string canonical; // links resolved, also for files that do not exist yet
  std::optional<std::pair<dev_t, ino_t>> inode;
};

Identity identify(const std::string& role, const std::string& path) {
  Identity id{role, path, "", std::nullopt};
  std::error_code ec;
  id.canonical = fs::weakly_canonical(fs::absolute(path, ec), ec).string();
  struct stat s {};
  if (::stat(path.c_str(), &s) == 0)
    id.inode = std::make_pair(s.st_dev, s.st_ino);
  return id;
}

bool same(const Identity& a, const Identity& b) {
  return a.canonical == b.canonical || (a.inode && b.inode && *a.inode == *b.inode);
}

std::string regex_escape(const std::string& text) {
  static const std::regex special(R"([.^$|()\[\]{}*+?\\])");
  return std::regex_replace(text, special, R"(\$&)");
}

} // namespace

void check_distinct_files(const RunFiles& files) {
  std::vector<Identity> inputs, outputs;
  for (const std::string& f : files.inputs)
    if (!f.empty())
      inputs.push_back(identify("input", f));
  for (const std::string& f : files.outputs)
    if (!f.empty())
      outputs.push_back(identify("output", f));

  for (std::size_t i = 0; i < outputs.size(); ++i) {
    for (const Identity& in : inputs)
      if (same(outputs[i], in))
        throw Error("output '" + outputs[i].given + "' is the input file '" + in.given +
                    "': choose another output name (labelmesh never overwrites its input)");
    for (std::size_t j = 0; j < i; ++j)
      if (same(outputs[i], outputs[j]))
        throw Error("outputs '" + outputs[j].given + "' and '" + outputs[i].given +
                    "' are the same file: give each output its own name");
  }

  if (files.interface_pattern.empty())
    return;
  // P.EXT writes P_A_B.EXT in P's directory: no input or other output may look like that.
  const fs::path pattern = fs::path(identify("", files.interface_pattern).canonical);
  const std::string extension = pattern.extension().string();
  const std::string stem = pattern.stem().string();
  const std::regex generated(regex_escape(stem) + "_-?[0-9]+_-?[0-9]+" + regex_escape(extension));
  const auto check = [&](const Identity& f, const std::string& role) {
    const fs::path p(f.canonical);
    if (p.parent_path() == pattern.parent_path() &&
        std::regex_match(p.filename().string(), generated))
      throw Error("--interfaces '" + files.interface_pattern + "' would write files named like " +
                  role + " '" + f.given + "': choose another interface prefix");
  };
  for (const Identity& in : inputs)
    check(in, "the input");
  for (const Identity& out : outputs)
    check(out, "the output");
}

} // namespace labelmesh
