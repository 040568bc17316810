// Internal (not installed, not public): the strict YAML walking shared by the
// teleop file loaders (mapping.cpp, teleop_config.cpp). Every helper checks
// one node's shape and throws std::invalid_argument
//     "SOURCE:LINE:COL: error: KEY.PATH: what"
// pointing at it (line and column 1-based; 1:1 when yaml-cpp knows no place;
// "(file)" for an empty path).
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <string>
#include <vector>

namespace vap::teleop::yaml {

// "a mapping", "a list", "a scalar", "null" or "nothing".
const char* kind_name(const YAML::Node& node);
// `s` in single quotes, at most 60 characters, non-printable bytes as '?'.
std::string quoted(const std::string& s);
// "path.key", or "key" for an empty path.
std::string join(const std::string& path, const std::string& key);

// One key of a mapping, in file order.
struct Entry {
  std::string name;
  YAML::Node key;
  YAML::Node value;
};
using Entries = std::vector<Entry>;

const Entry* find(const Entries& entries, const std::string& name);

// How a whole file is read: its format tag (the value of the required first
// key `format`), the noun for messages ("a mapping file holds one") and the
// size limit.
struct FileRules {
  const char* format;
  const char* kind;
  std::size_t max_bytes;
};

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}
  const std::string& source() const { return source_; }

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& path, const std::string& what) const;

  // The entries of a mapping, in file order; keys must be plain strings from
  // `allowed`, each once.
  Entries entries(const YAML::Node& node, const std::string& path, const std::vector<std::string>& allowed) const;
  // As entries(), after checking that `node` is a mapping.
  Entries map_entries(const YAML::Node& node, const std::string& path, const std::vector<std::string>& allowed) const;
  // The entry `name`; "missing" at `parent` when absent.
  const Entry* required(const Entries& entries, const YAML::Node& parent, const std::string& path,
                        const char* name) const;

  // The top-level entries of `root`: a mapping whose keys are in `allowed`,
  // whose first key is `format` with the value rules.format.
  Entries top_level(const YAML::Node& root, const FileRules& rules, const std::vector<std::string>& allowed) const;

  // A plain (unquoted) scalar, for numbers and booleans; `what` names the type.
  std::string plain(const YAML::Node& node, const std::string& path, const char* what) const;
  std::string string(const YAML::Node& node, const std::string& path) const;
  // An unquoted integer of at most 9 digits, optionally signed (no range check).
  int integer(const YAML::Node& node, const std::string& path) const;
  // An unquoted number as the C locale reads it.
  double number(const YAML::Node& node, const std::string& path) const;
  // An unquoted true/True/TRUE/false/False/FALSE.
  bool boolean(const YAML::Node& node, const std::string& path) const;

  // The single document of `text` (rules.max_bytes at most): empty text, a
  // second document and invalid YAML are errors.
  YAML::Node load_document(const std::string& text, const FileRules& rules) const;
  // The bytes of the file `source()` (rules.max_bytes at most).
  std::string read_file(const FileRules& rules) const;

  // parse(root) on the single document of `text`; a YAML::Exception thrown
  // while walking it becomes an invalid_argument at its mark.
  template <class Parse>
  auto parse_document(const std::string& text, const FileRules& rules, Parse&& parse) const
      -> decltype(parse(YAML::Node{})) {
    const YAML::Node root = load_document(text, rules);
    try {
      return parse(root);
    } catch (const YAML::Exception& e) {
      fail(e.mark, "", e.msg);  // yaml-cpp may still throw on odd nodes
    }
  }

 private:
  std::string source_;
};

}  // namespace vap::teleop::yaml
