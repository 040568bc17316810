#include "yaml_reader.hpp"

#include <yaml-cpp/eventhandler.h>

#include <cctype>
#include <fstream>
#include <locale>
#include <sstream>
#include <stdexcept>

namespace vap::teleop::yaml {

namespace {

// Remembers where the newest document began; ignores everything else.
struct DocumentCounter : YAML::EventHandler {
  YAML::Mark last_start = YAML::Mark::null_mark();
  void OnDocumentStart(const YAML::Mark& mark) override { last_start = mark; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};

// "1 MiB" for a limit of 1 << 20 bytes, for messages.
std::string mebibytes(std::size_t bytes) { return std::to_string(bytes / (std::size_t{1} << 20)) + " MiB"; }

}  // namespace

const char* kind_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Scalar:
      return "a scalar";
    case YAML::NodeType::Null:
      return "null";
    default:
      return "nothing";
  }
}

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s.substr(0, 60)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  if (s.size() > 60) out += "...";
  return out + "'";
}

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

const Entry* find(const Entries& entries, const std::string& name) {
  for (const Entry& e : entries) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

void Reader::fail(const YAML::Mark& mark, const std::string& path, const std::string& what) const {
  const int line = mark.line < 0 ? 1 : mark.line + 1;  // yaml-cpp counts from 0, -1 when unknown
  const int column = mark.column < 0 ? 1 : mark.column + 1;
  throw std::invalid_argument(source_ + ":" + std::to_string(line) + ":" + std::to_string(column) +
                              ": error: " + (path.empty() ? "(file)" : path) + ": " + what);
}

Entries Reader::entries(const YAML::Node& node, const std::string& path,
                        const std::vector<std::string>& allowed) const {
  Entries out;
  for (auto it = node.begin(); it != node.end(); ++it) {
    const YAML::Node key = it->first;
    if (!key.IsScalar()) fail(key.Mark(), path, std::string("a key must be a string, got ") + kind_name(key));
    const std::string name = key.Scalar();
    bool known = false;
    for (const std::string& a : allowed) known = known || name == a;
    if (!known) {
      std::string list;
      for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(key.Mark(), join(path, name), "unknown key (expected one of: " + list + ")");
    }
    if (find(out, name) != nullptr) fail(key.Mark(), join(path, name), "duplicate key");
    out.push_back({name, key, it->second});
  }
  return out;
}

Entries Reader::map_entries(const YAML::Node& node, const std::string& path,
                            const std::vector<std::string>& allowed) const {
  if (!node.IsMap()) fail(node.Mark(), path, std::string("must be a mapping, got ") + kind_name(node));
  return entries(node, path, allowed);
}

const Entry* Reader::required(const Entries& entries, const YAML::Node& parent, const std::string& path,
                              const char* name) const {
  const Entry* e = find(entries, name);
  if (e == nullptr) fail(parent.Mark(), join(path, name), "missing");
  return e;
}

Entries Reader::top_level(const YAML::Node& root, const FileRules& rules,
                          const std::vector<std::string>& allowed) const {
  if (!root.IsMap()) fail(root.Mark(), "", std::string("must be a mapping, got ") + kind_name(root));
  Entries top = entries(root, "", allowed);
  const Entry* format = find(top, "format");
  if (format == nullptr)
    fail(root.Mark(), "format", std::string("missing: the file starts with `format: ") + rules.format + "`");
  if (format != &top.front()) fail(format->key.Mark(), "format", "must be the first key");
  const std::string name = string(format->value, "format");
  if (name != rules.format)
    fail(format->value.Mark(), "format", "unsupported " + quoted(name) + ", expected " + rules.format);
  return top;
}

std::string Reader::plain(const YAML::Node& node, const std::string& path, const char* what) const {
  if (!node.IsScalar() || node.Tag() != "?")
    fail(node.Mark(), path,
         std::string("must be ") + what + ", got " + (node.IsScalar() ? "a quoted string" : kind_name(node)));
  return node.Scalar();
}

std::string Reader::string(const YAML::Node& node, const std::string& path) const {
  if (!node.IsScalar()) fail(node.Mark(), path, std::string("must be a string, got ") + kind_name(node));
  return node.Scalar();
}

int Reader::integer(const YAML::Node& node, const std::string& path) const {
  const std::string text = plain(node, path, "an integer");
  std::size_t i = (!text.empty() && (text[0] == '-' || text[0] == '+')) ? 1 : 0;
  const bool digits =
      i < text.size() && text.size() - i <= 9 && text.find_first_not_of("0123456789", i) == std::string::npos;
  if (!digits) fail(node.Mark(), path, "must be an integer, got " + quoted(text));
  return std::stoi(text);  // at most 9 digits: fits
}

double Reader::number(const YAML::Node& node, const std::string& path) const {
  const std::string text = plain(node, path, "a number");
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  double value = 0.0;
  in >> value;
  if (in.fail() || !(in >> std::ws).eof()) fail(node.Mark(), path, "must be a number, got " + quoted(text));
  return value;
}

bool Reader::boolean(const YAML::Node& node, const std::string& path) const {
  const std::string text = plain(node, path, "true or false");
  if (text == "true" || text == "True" || text == "TRUE") return true;
  if (text == "false" || text == "False" || text == "FALSE") return false;
  fail(node.Mark(), path, "must be true or false, got " + quoted(text));
}

YAML::Node Reader::load_document(const std::string& text, const FileRules& rules) const {
  const YAML::Mark start = YAML::Mark::null_mark();  // reads "1:1"
  if (text.size() > rules.max_bytes) {
    fail(start, "",
         "file is " + std::to_string(text.size()) + " bytes, over the limit of " + std::to_string(rules.max_bytes) +
             " (" + mebibytes(rules.max_bytes) + ")");
  }
  // Count the documents with the event parser first: yaml-cpp 0.7's LoadAll
  // never returns on some inputs (a stray ',' at block level yields endless
  // empty documents; found by MappingFuzz), so at most two are asked for.
  try {
    std::istringstream in(text);
    YAML::Parser events(in);
    DocumentCounter counter;
    if (!events.HandleNextDocument(counter)) {
      fail(start, "", std::string("empty: expected a mapping starting with `format: ") + rules.format + "`");
    }
    if (events.HandleNextDocument(counter)) {
      fail(counter.last_start, "", std::string("a second YAML document (a ") + rules.kind + " file holds one)");
    }
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail(e.mark, "", "invalid YAML: " + e.msg);
  }
}

std::string Reader::read_file(const FileRules& rules) const {
  const YAML::Mark start = YAML::Mark::null_mark();
  std::ifstream in(source_, std::ios::binary);
  if (!in) fail(start, "", "cannot open the file");
  std::string text;
  char buffer[65536];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    text.append(buffer, static_cast<std::size_t>(in.gcount()));
    if (text.size() > rules.max_bytes) {
      fail(start, "",
           "file is over the limit of " + std::to_string(rules.max_bytes) + " bytes (" + mebibytes(rules.max_bytes) +
               ")");
    }
  }
  if (in.bad()) fail(start, "", "cannot read the file");
  return text;
}

}  // namespace vap::teleop::yaml
