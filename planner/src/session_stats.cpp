#include "planner/session_stats.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "planner/report.hpp"
#include "planner/task_loader.hpp"
#include "utf8.hpp"

namespace vap::planner {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using OrderedJson = nlohmann::ordered_json;

const char* to_string(Blame blame) { return blame == Blame::All ? "all" : "last"; }

const char* to_string(SoftErrors soft_errors) { return soft_errors == SoftErrors::Fail ? "fail" : "fold"; }

std::optional<SoftErrors> parse_soft_errors(const std::string& text) {
  if (text == "fail") return SoftErrors::Fail;
  if (text == "fold") return SoftErrors::Fold;
  return std::nullopt;
}

const char* to_string(GroupBy by) {
  switch (by) {
    case GroupBy::Subject:
      return "subject";
    case GroupBy::Trial:
      return "trial";
    case GroupBy::Condition:
      return "condition";
    case GroupBy::None:
      break;
  }
  return "none";
}

std::string SessionWarning::text() const {
  return file + (line ? ":" + std::to_string(line) : std::string()) + ": warning: " + message;
}

namespace {

// ---- Reading lines with a bounded buffer.
class LineReader {
 public:
  LineReader(std::istream& in, std::size_t cap) : in_(in), cap_(cap), buffer_(65536) {}

  // The next line without its '\n' (at most cap_ bytes kept); `length` is
  // its full length. False at the end of the stream.
  bool next(std::string& line, std::size_t& length) {
    line.clear();
    length = 0;
    bool any = false;
    for (;;) {
      if (pos_ == end_ && !fill()) return any;
      any = true;
      const char* begin = buffer_.data() + pos_;
      const auto* newline = static_cast<const char*>(std::memchr(begin, '\n', end_ - pos_));
      const std::size_t chunk = newline ? static_cast<std::size_t>(newline - begin) : end_ - pos_;
      if (line.size() < cap_ + 1) line.append(begin, std::min(chunk, cap_ + 1 - line.size()));
      length += chunk;
      pos_ += chunk;
      if (newline) {
        ++pos_;
        return true;
      }
    }
  }

 private:
  bool fill() {
    if (eof_) return false;
    in_.read(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    if (in_.bad()) throw SessionInputError("read error");
    end_ = static_cast<std::size_t>(in_.gcount());
    pos_ = 0;
    if (end_ == 0) eof_ = true;
    return end_ > 0;
  }

  std::istream& in_;
  std::size_t cap_;
  std::vector<char> buffer_;
  std::size_t pos_ = 0, end_ = 0;
  bool eof_ = false;
};

// First byte of an invalid UTF-8 sequence, or npos (RFC 3629).
std::size_t invalid_utf8(const std::string& text) {
  const auto* b = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t size = text.size();
  std::size_t i = 0;
  while (i < size) {
    const unsigned char c = b[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    const std::size_t length = detail::utf8_sequence_length(b, i, size);
    if (length == 0) return i;
    i += length;
  }
  return std::string::npos;
}

// Deepest nesting of [ and { outside strings.
int nesting_depth(const std::string& text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escape = false;
  for (char c : text) {
    if (in_string) {
      if (escape) {
        escape = false;
      } else if (c == '\\') {
        escape = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

// A string for a message: JSON-quoted, at most 40 characters of it.
std::string quoted(const std::string& text) {
  std::string cut = text.size() > 40 ? text.substr(0, 40) : text;
  // Do not cut a UTF-8 sequence in two.
  while (!cut.empty() && invalid_utf8(cut) != std::string::npos) cut.pop_back();
  return Json(cut).dump() + (text.size() > 40 ? "..." : "");
}

const char* type_name(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null:
      return "null";
    case Json::value_t::boolean:
      return "a boolean";
    case Json::value_t::string:
      return "a string";
    case Json::value_t::array:
      return "an array";
    case Json::value_t::object:
      return "an object";
    case Json::value_t::number_float:
      return "a non-integer number";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
      return "an integer";
    default:
      return "something else";
  }
}

struct BadEvent {
  std::string message;
};

bool valid_id(const std::string& id) {
  if (id.empty() || id.size() > 256) return false;
  auto head = [](char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; };
  if (!head(id[0])) return false;
  for (char c : id) {
    if (!head(c) && !(c >= '0' && c <= '9') && c != '-') return false;
  }
  return true;
}

// Typed access to the fields of one event; every failure is a BadEvent.
class Fields {
 public:
  Fields(const Json& j, std::string event) : j_(j), event_(std::move(event)) {}

  const Json& get(const char* key) const {
    read_.insert(key);
    auto it = j_.find(key);
    if (it == j_.end()) throw BadEvent{event_ + " without '" + key + "'"};
    return *it;
  }
  // An optional key: null when absent.
  const Json* find(const char* key) const {
    read_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  // The keys no accessor asked for ("event" aside), in the line's order.
  std::vector<std::string> unread() const {
    std::vector<std::string> out;
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (it.key() != "event" && read_.count(it.key()) == 0) out.push_back(it.key());
    }
    return out;
  }
  [[noreturn]] void wrong(const char* key, const char* expected) const {
    throw BadEvent{event_ + " '" + key + "' must be " + expected + ", found " + type_name(get(key))};
  }
  double number(const char* key) const {
    const double x = real(key);
    if (x < 0) throw BadEvent{event_ + " '" + key + "' must be a finite number >= 0"};
    return x;
  }
  double real(const char* key) const {
    const Json& v = get(key);
    if (!v.is_number()) wrong(key, "a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) throw BadEvent{event_ + " '" + key + "' must be a finite number"};
    return x;
  }
  // A string that must be one of `values`.
  const std::string& one_of(const char* key, std::initializer_list<const char*> values) const {
    const std::string& s = string(key);
    std::string list;
    for (const char* v : values) {
      if (s == v) return s;
      list += (list.empty() ? "\"" : ", \"") + std::string(v) + "\"";
    }
    throw BadEvent{event_ + " '" + key + "' must be one of " + list + ", found " + quoted(s)};
  }
  int integer(const char* key, long long least) const {
    const Json& v = get(key);
    if (!v.is_number_integer()) wrong(key, "an integer");
    constexpr long long kMost = 1000000000;
    long long x = 0;
    if (v.is_number_unsigned()) {
      const auto u = v.get<unsigned long long>();
      x = u > static_cast<unsigned long long>(kMost) ? kMost + 1 : static_cast<long long>(u);
    } else {
      x = v.get<long long>();
    }
    if (x < least || x > kMost) {
      throw BadEvent{event_ + " '" + key + "' must be from " + std::to_string(least) + " to " + std::to_string(kMost)};
    }
    return static_cast<int>(x);
  }
  const std::string& string(const char* key) const {
    const Json& v = get(key);
    if (!v.is_string()) wrong(key, "a string");
    return v.get_ref<const std::string&>();
  }
  bool boolean(const char* key) const {
    const Json& v = get(key);
    if (!v.is_boolean()) wrong(key, "a boolean");
    return v.get<bool>();
  }
  std::string id(const char* key) const {
    const std::string& s = string(key);
    if (!valid_id(s)) throw BadEvent{event_ + " '" + key + "' " + quoted(s) + " is not a valid id"};
    return s;
  }
  Mode mode(const char* key) const { return mode_of(string(key), key); }
  Mode mode_of(const std::string& s, const std::string& what) const {
    if (s == "autonomous") return Mode::Autonomous;
    if (s == "manual") return Mode::Manual;
    throw BadEvent{event_ + " '" + what + "' must be \"autonomous\" or \"manual\", found " + quoted(s)};
  }
  std::string planner(const char* key) const {
    const std::string& s = string(key);
    if (s != "vap" && s != "vap+" && s != "fixed") {
      throw BadEvent{event_ + " '" + key + "' must be \"vap\", \"vap+\" or \"fixed\", found " + quoted(s)};
    }
    return s;
  }
  ModuleOutcome module_outcome(const char* key) const {
    const std::string& s = string(key);
    if (s == "success") return ModuleOutcome::Success;
    if (s == "soft_error") return ModuleOutcome::SoftError;
    if (s == "hard_fault") return ModuleOutcome::HardFault;
    throw BadEvent{event_ + " '" + key + "' must be \"success\", \"soft_error\" or \"hard_fault\", found " + quoted(s)};
  }
  TrialOutcome trial_outcome(const char* key) const {
    const std::string& s = string(key);
    if (s == "success") return TrialOutcome::Success;
    if (s == "failure") return TrialOutcome::Failure;
    if (s == "aborted") return TrialOutcome::Aborted;
    throw BadEvent{event_ + " '" + key + "' must be \"success\", \"failure\" or \"aborted\", found " + quoted(s)};
  }
  void plan(const char* key) const {
    const Json& v = get(key);
    if (!v.is_object()) wrong(key, "an object (subtask id -> mode)");
    for (const auto& [subtask, mode] : v.items()) {
      if (!valid_id(subtask)) throw BadEvent{event_ + " 'plan' key " + quoted(subtask) + " is not a valid id"};
      if (!mode.is_string()) throw BadEvent{event_ + " 'plan' mode of '" + subtask + "' must be a string"};
      mode_of(mode.get_ref<const std::string&>(), "plan." + subtask);
    }
  }

 private:
  const Json& j_;
  std::string event_;
  mutable std::set<std::string> read_;
};

// The state of one events file being read.
class EventsReader {
 public:
  EventsReader(const std::string& file, const SessionInfo& info, SessionData& data, const ReadOptions& options)
      : file_(file), data_(data), options_(options), subject_(info.subject), condition_(info.condition) {}

  void line(std::size_t number, const std::string& text, std::size_t length) {
    line_ = number;
    if (length > kMaxEventLineBytes) {
      return warn(SessionWarning::Kind::Malformed, "line of " + std::to_string(length) +
                                                       " bytes is over the limit of " +
                                                       std::to_string(kMaxEventLineBytes) + " (1 MiB): skipped");
    }
    if (text.find_first_not_of(" \t\r") == std::string::npos) {
      return warn(SessionWarning::Kind::Malformed, "empty line");
    }
    const std::size_t bad = invalid_utf8(text);
    if (bad != std::string::npos) {
      return warn(SessionWarning::Kind::Malformed,
                  "invalid UTF-8 (binary data?) at byte " + std::to_string(bad + 1) + ": line skipped");
    }
    if (nesting_depth(text) > kMaxEventJsonDepth) {
      return warn(SessionWarning::Kind::Malformed,
                  "JSON nested deeper than " + std::to_string(kMaxEventJsonDepth) + " levels: line skipped");
    }
    Json j;
    try {
      j = Json::parse(text);
    } catch (const Json::parse_error& e) {
      if (e.byte >= text.size()) {
        return warn(SessionWarning::Kind::Malformed,
                    "truncated line: the JSON value ends early (at byte " + std::to_string(text.size()) + ")");
      }
      return warn(SessionWarning::Kind::Malformed, "not JSON: syntax error at byte " + std::to_string(e.byte));
    } catch (const Json::exception&) {
      return warn(SessionWarning::Kind::Malformed, "not JSON");
    }
    if (!j.is_object()) {
      return warn(SessionWarning::Kind::Malformed,
                  std::string("an event must be a JSON object, found ") + type_name(j));
    }
    try {
      event(j);
    } catch (const BadEvent& e) {
      warn(SessionWarning::Kind::Malformed, e.message + ": line skipped");
    } catch (const Json::exception&) {
      warn(SessionWarning::Kind::Malformed, "unexpected JSON value: line skipped");
    }
  }

  void finish() {
    if (open_) unfinished();
  }

 private:
  void warn(SessionWarning::Kind kind, std::string message, std::size_t line = 0) {
    ++data_.warning_count;
    if (kind == SessionWarning::Kind::Malformed) ++data_.malformed_lines;
    if (kind == SessionWarning::Kind::Inconsistent) ++data_.inconsistent_lines;
    if (kind == SessionWarning::Kind::Unfinished) ++data_.unfinished_trials;
    if (kind == SessionWarning::Kind::Unknown) ++data_.unknown;
    if (data_.warnings.size() < options_.max_warnings) {
      data_.warnings.push_back({kind, file_, line ? line : line_, std::move(message)});
    }
  }

  void unfinished() {
    warn(SessionWarning::Kind::Unfinished,
         "trial " + std::to_string(open_->trial) + " (started here) has no trial_end: ignored as unfinished",
         open_->line);
    open_.reset();
  }

  // Reads one event; event types and keys it does not know are warned about
  // and ignored (docs/sessions.md: a newer station may write more).
  void event(const Json& j) {
    auto it = j.find("event");
    if (it == j.end()) throw BadEvent{"an event without 'event'"};
    if (!it->is_string()) throw BadEvent{std::string("'event' must be a string, found ") + type_name(*it)};
    const std::string name = it->get<std::string>();
    const Fields f(j, name);
    if (!trial_event(f, name) && !side_event(f, name)) {
      return warn(SessionWarning::Kind::Unknown, "unknown event " + quoted(name) + ": ignored");
    }
    const std::vector<std::string> unread = f.unread();
    if (unread.empty()) return;
    std::string keys;
    for (const std::string& k : unread) keys += (keys.empty() ? "" : ", ") + quoted(k);
    warn(SessionWarning::Kind::Unknown, name + " has keys this reader does not know: " + keys + ": ignored");
  }

  // The events that make up the trials; false for another name.
  bool trial_event(const Fields& f, const std::string& name) {
    if (name == "session_start") {
      f.number("t");
      std::string subject = f.string("subject"), condition = f.string("condition");
      f.string("task");
      f.string("task_sha256");
      f.string("wall");
      if (open_) unfinished();
      skipping_.reset();
      subject_ = std::move(subject);
      condition_ = std::move(condition);
    } else if (name == "trial_start") {
      trial_start(f);
    } else if (name == "module_start") {
      f.number("t");
      const int trial = f.integer("trial", 1);
      f.string("node");
      f.id("subtask");
      f.mode("mode");
      in_trial(trial, "module_start");
    } else if (name == "module_end") {
      f.number("t");
      const int trial = f.integer("trial", 1);
      ModuleRun run;
      run.node = f.string("node");
      run.subtask = f.id("subtask");
      run.mode = f.mode("mode");
      run.outcome = f.module_outcome("outcome");
      run.duration = f.number("duration");
      if (in_trial(trial, "module_end")) open_->runs.push_back(std::move(run));
    } else if (name == "trial_end") {
      trial_end(f);
    } else {
      return false;
    }
    return true;
  }

  // The events the statistics do not use, checked all the same; false for
  // another name.
  bool side_event(const Fields& f, const std::string& name) {
    if (name != "level_changed" && name != "estop" && name != "estop_resolved" && name != "plan_changed" &&
        name != "note") {
      return false;
    }
    f.number("t");
    if (name == "level_changed") {
      f.integer("level", 0);
      f.planner("planner");
    } else if (name == "estop") {
      f.boolean("engaged");
      // Older recorders wrote no source.
      if (f.find("source")) f.one_of("source", {"key", "joystick", "topic", "signal", "api"});
    } else if (name == "estop_resolved") {
      const int trial = f.integer("trial", 1);
      f.one_of("choice", {"resume", "fail", "abort"});
      in_trial(trial, "estop_resolved");
    } else if (name == "plan_changed") {
      f.integer("from_level", 0);
      f.integer("to_level", 0);
      f.planner("planner");
      f.plan("plan");
      f.string("reason");
      f.real("expected_gain");
      f.real("p_better");
    } else {
      f.string("text");
    }
    return true;
  }

  void trial_end(const Fields& f) {
    f.number("t");
    const int trial = f.integer("trial", 1);
    const TrialOutcome outcome = f.trial_outcome("outcome");
    const double duration = f.number("duration");
    if (skipping_ && *skipping_ == trial && !open_) {
      skipping_.reset();
      return;
    }
    if (!in_trial(trial, "trial_end")) return;
    open_->outcome = outcome;
    open_->duration = duration;
    ended_.emplace(trial, open_->line);
    data_.trials.push_back(std::move(*open_));
    open_.reset();
  }

  void trial_start(const Fields& f) {
    f.number("t");
    TrialRecord r;
    r.trial = f.integer("trial", 1);
    r.level = f.integer("level", 0);
    r.planner = f.planner("planner");
    f.plan("plan");
    skipping_.reset();
    if (open_ && open_->trial == r.trial) {
      return warn(SessionWarning::Kind::Inconsistent, "trial_start of trial " + std::to_string(r.trial) +
                                                          " again while it runs (a duplicate line?): ignored");
    }
    if (open_) unfinished();
    auto done = ended_.find(r.trial);
    if (done != ended_.end()) {
      skipping_ = r.trial;
      return warn(SessionWarning::Kind::Inconsistent,
                  "trial " + std::to_string(r.trial) + " was already recorded (trial_start at line " +
                      std::to_string(done->second) + "): this second trial " + std::to_string(r.trial) + " is ignored");
    }
    r.file = file_;
    r.line = line_;
    r.subject = subject_;
    r.condition = condition_;
    open_ = std::move(r);
  }

  // Whether an event of trial `trial` belongs to the open trial; warns if not.
  bool in_trial(int trial, const char* what) {
    if (skipping_ && *skipping_ == trial && !open_) return false;  // inside an ignored duplicate trial
    if (!open_) {
      warn(SessionWarning::Kind::Inconsistent, std::string(what) + " of trial " + std::to_string(trial) +
                                                   " outside any trial (no trial_start before it): ignored");
      return false;
    }
    if (open_->trial != trial) {
      warn(SessionWarning::Kind::Inconsistent, std::string(what) + " of trial " + std::to_string(trial) +
                                                   " while trial " + std::to_string(open_->trial) + " runs: ignored");
      return false;
    }
    return true;
  }

  const std::string& file_;
  SessionData& data_;
  const ReadOptions& options_;
  std::string subject_, condition_;
  std::size_t line_ = 0;
  std::optional<TrialRecord> open_;
  std::map<int, std::size_t> ended_;  // trial number -> line of its trial_start
  std::optional<int> skipping_;       // a duplicate trial number being ignored
};

void session_warning(SessionData& data, const ReadOptions& options, const std::string& file, std::string message) {
  ++data.warning_count;
  if (data.warnings.size() < options.max_warnings) {
    data.warnings.push_back({SessionWarning::Kind::Session, file, 0, std::move(message)});
  }
}

bool readable_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  std::ifstream in(path, std::ios::binary);
  return static_cast<bool>(in);
}

// Reads DIR/session.json; nullopt (and a warning) when missing or invalid.
std::optional<SessionInfo> read_session_json(const fs::path& dir, SessionData& data, const ReadOptions& options) {
  const fs::path path = dir / "session.json";
  const std::string label = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    session_warning(data, options, label, "cannot read session.json (subject and condition come from the events)");
    return std::nullopt;
  }
  std::string text;
  char buffer[65536];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    text.append(buffer, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxSessionJsonBytes) {
      session_warning(data, options, label, "over 1 MiB: ignored");
      return std::nullopt;
    }
  }
  Json j;
  try {
    if (invalid_utf8(text) != std::string::npos || nesting_depth(text) > kMaxEventJsonDepth) throw BadEvent{};
    j = Json::parse(text);
  } catch (...) {
    session_warning(data, options, label, "not valid JSON: ignored");
    return std::nullopt;
  }
  if (!j.is_object()) {
    session_warning(data, options, label, "not a JSON object: ignored");
    return std::nullopt;
  }
  auto format = j.find("format");
  if (format == j.end() || !format->is_string() || format->get<std::string>() != "vap-session/1") {
    session_warning(data, options, label, "'format' is not \"vap-session/1\" (read anyway)");
  }
  SessionInfo info;
  auto field = [&](const char* key, std::string& into) {
    auto it = j.find(key);
    if (it == j.end()) return false;
    if (!it->is_string()) {
      session_warning(data, options, label, std::string("'") + key + "' is not a string: ignored");
      return false;
    }
    into = it->get<std::string>();
    return true;
  };
  field("subject", info.subject);
  field("condition", info.condition);
  field("task", info.task);
  if (!field("task_file", info.task_file)) field("task_path", info.task_file);
  field("task_sha256", info.task_sha256);
  return info;
}

// Mean and sample variance, one value at a time (Welford).
struct Moments {
  int n = 0;
  double mean = 0.0, m2 = 0.0;
  void add(double x) {
    ++n;
    const double d = x - mean;
    mean += d / n;
    m2 += d * (x - mean);
  }
  double variance() const { return n < 2 ? std::numeric_limits<double>::quiet_NaN() : std::max(0.0, m2 / (n - 1)); }
};

}  // namespace

void read_events(std::istream& in, const std::string& file, const SessionInfo& info, SessionData& data,
                 const ReadOptions& options) {
  EventsReader reader(file, info, data, options);
  LineReader lines(in, kMaxEventLineBytes);
  std::string text;
  std::size_t length = 0, number = 0;
  while (lines.next(text, length)) {
    ++data.lines;
    reader.line(++number, text, length);
  }
  reader.finish();
}

SessionData read_sessions(const std::vector<std::string>& paths, const ReadOptions& options) {
  SessionData data;
  for (const std::string& path : paths) {
    SessionFile file;
    std::error_code ec;
    fs::path events = path;
    if (fs::is_directory(path, ec)) {
      events = fs::path(path) / "events.jsonl";
      file.info = read_session_json(path, data, options);
      if (file.info && !file.info->task_file.empty()) {
        const fs::path task = file.info->task_file;
        for (const fs::path& candidate :
             task.is_absolute() ? std::vector<fs::path>{task} : std::vector<fs::path>{fs::path(path) / task, task}) {
          if (readable_file(candidate)) {
            file.task_path = candidate.string();
            break;
          }
        }
      }
    }
    file.events_path = events.string();
    if (fs::is_directory(events, ec))
      throw SessionInputError(file.events_path + ": is a directory, not an events file");
    std::ifstream in(events, std::ios::binary);
    if (!in) throw SessionInputError(file.events_path + ": cannot open the file");
    try {
      read_events(in, file.events_path, file.info.value_or(SessionInfo{}), data, options);
    } catch (const SessionInputError& e) {
      throw SessionInputError(file.events_path + ": " + e.what());
    }
    data.files.push_back(std::move(file));
  }
  number_trials(data.trials);
  return data;
}

void number_trials(std::vector<TrialRecord>& trials) {
  std::map<std::string, int> counts;
  for (TrialRecord& t : trials) t.index = t.outcome == TrialOutcome::Aborted ? 0 : ++counts[t.subject];
}

Interval wilson_interval(int successes, int n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double nn = n;
  const double phat = static_cast<double>(successes) / nn;
  const double z2 = z * z;
  const double denominator = 1.0 + z2 / nn;
  const double center = (phat + z2 / (2.0 * nn)) / denominator;
  const double half = z / denominator * std::sqrt(std::max(0.0, phat * (1.0 - phat) / nn + z2 / (4.0 * nn * nn)));
  return {std::max(0.0, center - half), std::min(1.0, center + half)};
}

std::optional<int> favoured_level(const std::vector<LevelSummary>& levels) {
  const LevelSummary* best = nullptr;
  auto better = [](const LevelSummary& a, const LevelSummary& b) {
    // failure rates as exact fractions: a.f / a.total vs b.f / b.total
    const long long at = a.successes + a.failures, bt = b.successes + b.failures;
    const long long lhs = static_cast<long long>(a.failures) * bt, rhs = static_cast<long long>(b.failures) * at;
    if (lhs != rhs) return lhs < rhs;
    const double scale = std::max(std::fabs(a.duration_mean), std::fabs(b.duration_mean));
    if (std::fabs(a.duration_mean - b.duration_mean) > 1e-9 * scale) return a.duration_mean < b.duration_mean;
    return a.level > b.level;
  };
  for (const LevelSummary& l : levels) {
    if (l.successes + l.failures == 0) continue;
    if (!best || better(l, *best)) best = &l;
  }
  if (!best) return std::nullopt;
  return best->level;
}

void order_modules(std::vector<ModuleEstimate>& modules, const Task* task) {
  auto rank = [task](const ModuleEstimate& m) {
    const int i = task ? task->subtask_index(m.subtask) : -1;
    return i < 0 ? std::numeric_limits<int>::max() : i;
  };
  std::stable_sort(modules.begin(), modules.end(), [&](const ModuleEstimate& a, const ModuleEstimate& b) {
    const int ra = rank(a), rb = rank(b);
    if (ra != rb) return ra < rb;
    if (a.subtask != b.subtask) return a.subtask < b.subtask;
    return index_of(a.mode) < index_of(b.mode);
  });
}

std::vector<ModuleRun> fold_soft_errors(const std::vector<ModuleRun>& runs) {
  std::vector<ModuleRun> out;
  std::optional<ModuleRun> pending;  // soft errors of one module waiting for its retry
  for (const ModuleRun& r : runs) {
    if (pending && (pending->subtask != r.subtask || pending->mode != r.mode)) {
      out.push_back(*pending);
      pending.reset();
    }
    ModuleRun run = r;
    if (pending) run.duration += pending->duration;
    pending.reset();
    if (run.outcome == ModuleOutcome::SoftError) {
      pending = run;
    } else {
      out.push_back(run);
    }
  }
  if (pending) out.push_back(*pending);
  return out;
}

namespace {

// One execution of a module as the estimates count it.
struct Execution {
  ModuleRun run;
  bool failed = false;
};

// The executions of a counted trial: its runs (with SoftErrors::Fold, each
// soft error folded into the retry after it), each failed when it did not
// succeed or, under Blame::All, when a hard fault came later in the trial.
// estimate and estimate_nodes both count through it, so that a module's
// estimate and its node estimates agree.
std::vector<Execution> executions(const TrialRecord& t, Blame blame, SoftErrors soft_errors) {
  const std::vector<ModuleRun> runs = soft_errors == SoftErrors::Fold ? fold_soft_errors(t.runs) : t.runs;
  std::size_t last_fault = 0;  // 1 + index of the last hard fault; 0 without one
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].outcome == ModuleOutcome::HardFault) last_fault = i + 1;
  }
  std::vector<Execution> out;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const bool failed = runs[i].outcome != ModuleOutcome::Success || (blame == Blame::All && i + 1 < last_fault);
    out.push_back({runs[i], failed});
  }
  return out;
}

// p = 1 - failures / n with its 95% Wilson interval.
void set_proportion(int n, int failures, double& p, double& low, double& high) {
  p = 1.0 - static_cast<double>(failures) / n;
  const Interval ci = wilson_interval(n - failures, n);
  low = ci.low;
  high = ci.high;
}

}  // namespace

Estimates estimate(const std::vector<const TrialRecord*>& trials, Blame blame, const Task* task,
                   SoftErrors soft_errors) {
  struct ModuleAcc {
    int failures = 0;
    Moments durations;
  };
  struct LevelAcc {
    int successes = 0, failures = 0;
    Moments durations;
  };
  std::map<std::pair<std::string, int>, ModuleAcc> modules;
  std::map<int, LevelAcc> levels;
  Estimates e;
  for (const TrialRecord* t : trials) {
    if (t->outcome == TrialOutcome::Aborted) {
      ++e.aborted;
      continue;
    }
    ++e.trials;
    for (const Execution& x : executions(*t, blame, soft_errors)) {
      ModuleAcc& m = modules[{x.run.subtask, index_of(x.run.mode)}];
      m.durations.add(x.run.duration);
      if (x.failed) ++m.failures;
    }
    LevelAcc& l = levels[t->level];
    l.durations.add(t->duration);
    (t->outcome == TrialOutcome::Success ? l.successes : l.failures)++;
  }
  for (const auto& [key, m] : modules) {
    ModuleEstimate out;
    out.subtask = key.first;
    out.mode = static_cast<Mode>(key.second);
    out.n = m.durations.n;
    out.failures = m.failures;
    set_proportion(out.n, out.failures, out.p, out.p_low, out.p_high);
    out.cost = m.durations.mean;
    out.cost_sd = std::sqrt(m.durations.variance());
    e.modules.push_back(std::move(out));
  }
  order_modules(e.modules, task);
  for (const auto& [level, l] : levels) {
    LevelSummary s;
    s.level = level;
    s.trials = l.durations.n;
    s.successes = l.successes;
    s.failures = l.failures;
    s.duration_mean = l.durations.mean;
    s.duration_var = l.durations.variance();
    s.failure_rate = static_cast<double>(l.failures) / (l.successes + l.failures);
    e.levels.push_back(s);
  }
  e.favoured_level = favoured_level(e.levels);
  return e;
}

std::vector<NodeEstimate> estimate_nodes(const std::vector<const TrialRecord*>& trials, Blame blame, const Task& task,
                                         SoftErrors soft_errors) {
  std::vector<int> nodes_of(task.subtasks.size(), 0);  // nodes that run each subtask
  for (const Node& n : task.nodes) {
    if (n.subtask >= 0) ++nodes_of[static_cast<std::size_t>(n.subtask)];
  }
  std::map<std::pair<int, int>, std::pair<int, int>> counts;  // (node, mode) -> (n, failures)
  for (const TrialRecord* t : trials) {
    if (t->outcome == TrialOutcome::Aborted) continue;
    for (const Execution& x : executions(*t, blame, soft_errors)) {
      const int node = task.node_index(x.run.node);
      const int s = node < 0 ? -1 : task.nodes[static_cast<std::size_t>(node)].subtask;
      if (s < 0 || nodes_of[static_cast<std::size_t>(s)] < 2) continue;
      const Subtask& subtask = task.subtasks[static_cast<std::size_t>(s)];
      if (subtask.id != x.run.subtask || !subtask.module(x.run.mode)) continue;
      std::pair<int, int>& c = counts[{node, index_of(x.run.mode)}];
      ++c.first;
      c.second += x.failed ? 1 : 0;
    }
  }
  std::vector<NodeEstimate> out;
  for (const auto& [key, c] : counts) {
    const Node& node = task.nodes[static_cast<std::size_t>(key.first)];
    NodeEstimate e;
    e.node = node.id;
    e.subtask = task.subtasks[static_cast<std::size_t>(node.subtask)].id;
    e.mode = static_cast<Mode>(key.second);
    e.n = c.first;
    e.failures = c.second;
    set_proportion(e.n, e.failures, e.p, e.p_low, e.p_high);
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<const TrialRecord*> trial_pointers(const SessionData& data) {
  std::vector<const TrialRecord*> out;
  out.reserve(data.trials.size());
  for (const TrialRecord& t : data.trials) out.push_back(&t);
  return out;
}

StatsReport compute_stats(const SessionData& data, const StatsOptions& options, const Task* task) {
  StatsReport report;
  report.blame = options.blame;
  report.soft_errors = options.soft_errors;
  report.by = options.by;
  const std::vector<const TrialRecord*> all = trial_pointers(data);
  report.all = estimate(all, options.blame, task, options.soft_errors);
  if (options.by == GroupBy::None) return report;
  std::map<std::string, std::vector<const TrialRecord*>> by_text;
  std::map<int, std::vector<const TrialRecord*>> by_index;
  for (const TrialRecord* t : all) {
    if (t->outcome == TrialOutcome::Aborted) continue;
    if (options.by == GroupBy::Subject) by_text[t->subject].push_back(t);
    if (options.by == GroupBy::Condition) by_text[t->condition].push_back(t);
    if (options.by == GroupBy::Trial) by_index[t->index].push_back(t);
  }
  for (const auto& [key, trials] : by_text) {
    report.groups.emplace_back(key, estimate(trials, options.blame, task, options.soft_errors));
  }
  for (const auto& [key, trials] : by_index) {
    report.groups.emplace_back(std::to_string(key), estimate(trials, options.blame, task, options.soft_errors));
  }
  return report;
}

namespace {

OrderedJson number_or_null(double x) { return std::isfinite(x) ? OrderedJson(x) : OrderedJson(nullptr); }

OrderedJson modules_json(const Estimates& e) {
  OrderedJson list = OrderedJson::array();
  for (const ModuleEstimate& m : e.modules) {
    OrderedJson j;
    j["subtask"] = m.subtask;
    j["mode"] = to_string(m.mode);
    j["n"] = m.n;
    j["failures"] = m.failures;
    j["p"] = number_or_null(m.p);
    j["p_low"] = number_or_null(m.p_low);
    j["p_high"] = number_or_null(m.p_high);
    j["cost"] = number_or_null(m.cost);
    j["cost_sd"] = number_or_null(m.cost_sd);
    list.push_back(std::move(j));
  }
  return list;
}

OrderedJson levels_json(const Estimates& e) {
  OrderedJson list = OrderedJson::array();
  for (const LevelSummary& l : e.levels) {
    OrderedJson j;
    j["level"] = l.level;
    j["trials"] = l.trials;
    j["duration_mean"] = number_or_null(l.duration_mean);
    j["duration_var"] = number_or_null(l.duration_var);
    j["failure_rate"] = number_or_null(l.failure_rate);
    list.push_back(std::move(j));
  }
  return list;
}

OrderedJson favoured_json(const Estimates& e) {
  return e.favoured_level ? OrderedJson(*e.favoured_level) : OrderedJson(nullptr);
}

}  // namespace

void write_stats_json(std::ostream& out, const StatsReport& report) {
  OrderedJson j;
  j["format"] = "vap-stats/1";
  j["trials"] = report.all.trials;
  j["aborted"] = report.all.aborted;
  j["blame"] = to_string(report.blame);
  j["soft_errors"] = to_string(report.soft_errors);
  j["modules"] = modules_json(report.all);
  j["levels"] = levels_json(report.all);
  j["favoured_level"] = favoured_json(report.all);
  if (report.by == GroupBy::None) {
    j["groups"] = nullptr;
  } else {
    OrderedJson groups = OrderedJson::object();
    for (const auto& [key, e] : report.groups) {
      OrderedJson g;
      g["trials"] = e.trials;
      g["modules"] = modules_json(e);
      g["levels"] = levels_json(e);
      g["favoured_level"] = favoured_json(e);
      groups[key] = std::move(g);
    }
    j["groups"] = std::move(groups);
  }
  out << j.dump(2, ' ', false, OrderedJson::error_handler_t::replace) << "\n";
}

namespace {

std::string fixed(double x, int digits) {
  if (!std::isfinite(x)) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << x;
  return s.str();
}

// Prints rows as columns: the first `left` columns left-aligned, the rest right-aligned.
void table(std::ostream& out, const std::vector<std::vector<std::string>>& rows, std::size_t left,
           const std::string& indent) {
  std::vector<std::size_t> width;
  for (const auto& row : rows) {
    width.resize(std::max(width.size(), row.size()), 0);
    for (std::size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  }
  for (const auto& row : rows) {
    std::string line = indent;
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (c) line += "  ";
      const std::string pad(width[c] - row[c].size(), ' ');
      line += c < left ? row[c] + pad : pad + row[c];
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out << line << "\n";
  }
}

void estimates_text(std::ostream& out, const Estimates& e, const std::string& unit, const std::string& indent) {
  const std::string u = unit.empty() ? "" : " (" + unit + ")";
  out << indent << "Modules: p = 1 - failures/n with its 95% Wilson interval; cost = mean duration" << u
      << " +/- sample SD\n";
  if (e.modules.empty()) {
    out << indent << "  (no module executions)\n";
  } else {
    std::vector<std::vector<std::string>> rows{{"subtask", "mode", "n", "failures", "p", "95% interval", "cost", "sd"}};
    for (const ModuleEstimate& m : e.modules) {
      rows.push_back({m.subtask, to_string(m.mode), std::to_string(m.n), std::to_string(m.failures), fixed(m.p, 3),
                      "[" + fixed(m.p_low, 3) + ", " + fixed(m.p_high, 3) + "]", fixed(m.cost, 3),
                      fixed(m.cost_sd, 3)});
    }
    table(out, rows, 2, indent + "  ");
  }
  out << "\n"
      << indent << "Levels (autonomy level of each trial): trial duration" << u
      << ", failure rate = failures / (successes + failures)\n";
  if (e.levels.empty()) {
    out << indent << "  (no trials)\n";
    return;
  }
  std::vector<std::vector<std::string>> rows{
      {"level", "trials", "successes", "failures", "failure rate", "mean duration", "variance", ""}};
  for (const LevelSummary& l : e.levels) {
    rows.push_back({std::to_string(l.level), std::to_string(l.trials), std::to_string(l.successes),
                    std::to_string(l.failures), fixed(l.failure_rate, 3), fixed(l.duration_mean, 2),
                    fixed(l.duration_var, 2), e.favoured_level == l.level ? "<- favoured" : ""});
  }
  table(out, rows, 0, indent + "  ");
  out << indent << "Favoured level: " << (e.favoured_level ? std::to_string(*e.favoured_level) : "none")
      << " (least failure rate, then least mean duration, then more autonomy)\n";
}

}  // namespace

void write_node_estimates_text(std::ostream& out, const std::vector<NodeEstimate>& nodes) {
  out << "Modules per node (subtasks run at several nodes): p = 1 - failures/n with its 95% Wilson interval\n";
  if (nodes.empty()) {
    out << "  (no module executions at such nodes)\n";
    return;
  }
  std::vector<std::vector<std::string>> rows{{"node", "subtask", "mode", "n", "failures", "p", "95% interval"}};
  for (const NodeEstimate& e : nodes) {
    rows.push_back({e.node, e.subtask, to_string(e.mode), std::to_string(e.n), std::to_string(e.failures),
                    fixed(e.p, 3), "[" + fixed(e.p_low, 3) + ", " + fixed(e.p_high, 3) + "]"});
  }
  table(out, rows, 3, "  ");
}

void write_stats_text(std::ostream& out, const StatsReport& report, const SessionData& data,
                      const std::string& cost_unit) {
  out << report.all.trials << " trials counted (" << report.all.aborted << " aborted and " << data.unfinished_trials
      << " unfinished ignored) from " << data.files.size() << (data.files.size() == 1 ? " file" : " files")
      << "; blame rule: " << to_string(report.blame);
  if (report.soft_errors == SoftErrors::Fold) out << "; soft errors folded into their retries";
  if (data.bad_lines()) out << "; " << data.bad_lines() << " bad lines skipped (see the warnings)";
  out << "\n\n";
  estimates_text(out, report.all, cost_unit, "");
  if (report.by == GroupBy::None) return;
  for (const auto& [key, e] : report.groups) {
    out << "\n== " << to_string(report.by) << " " << (key.empty() ? "\"\"" : key) << ": " << e.trials
        << (e.trials == 1 ? " trial" : " trials") << "\n";
    estimates_text(out, e, cost_unit, "  ");
  }
}

namespace {

// The task file's text with the positions the loader recorded: columns count
// bytes, and the byte order mark takes no column (as in task_loader.cpp).
class TaskText {
 public:
  explicit TaskText(const std::string& text) : text_(text), bom_(text.compare(0, 3, "\xEF\xBB\xBF") == 0) {
    starts_.push_back(0);
    for (std::size_t i = 0; i < text.size(); ++i) {
      if (text[i] == '\n') starts_.push_back(i + 1);
    }
  }
  const std::string& text() const { return text_; }
  bool bom() const { return bom_; }

  // The byte offset of `at`; npos outside the text.
  std::size_t offset_of(SourceLocation at) const {
    if (at.line < 1 || at.column < 1 || static_cast<std::size_t>(at.line) > starts_.size()) return std::string::npos;
    const std::size_t o = starts_[at.line - 1] + (at.column - 1) + (at.line == 1 && bom_ ? 3 : 0);
    return o < text_.size() ? o : std::string::npos;
  }

  // The scalar at offset `o`: its value, and in `length` its length in the
  // text. "" for a quoted scalar with escapes (not a number to rewrite).
  std::string scalar_at(std::size_t o, std::size_t& length) const {
    const char q = text_[o];
    if (q == '"' || q == '\'') {
      std::string value;
      for (std::size_t i = o + 1; i < text_.size(); ++i) {
        const char c = text_[i];
        if (q == '"' && c == '\\') return "";
        if (c == q) {
          if (q == '\'' && i + 1 < text_.size() && text_[i + 1] == '\'') return "";
          length = i + 1 - o;
          return value;
        }
        value += c;
      }
      return "";
    }
    std::size_t i = o;
    while (i < text_.size() && !std::strchr(" \t\r\n,]}#", text_[i])) ++i;
    length = i - o;
    return text_.substr(o, length);
  }

  std::size_t line_start(std::size_t o) const {
    const std::size_t newline = o == 0 ? std::string::npos : text_.rfind('\n', o - 1);
    return newline == std::string::npos ? 0 : newline + 1;
  }
  // The end of the content of the line holding `o`: its "\r\n" or "\n", or the end of the text.
  std::size_t content_end(std::size_t o) const {
    std::size_t end = text_.find('\n', o);
    if (end == std::string::npos) return text_.size();
    if (end > o && text_[end - 1] == '\r') --end;
    return end;
  }
  // The line ending of the file at a content end: "\r\n" there, else "\n".
  std::string line_ending(std::size_t content_end) const {
    return text_.compare(content_end, 2, "\r\n") == 0 ? "\r\n" : "\n";
  }

 private:
  const std::string& text_;
  bool bom_;
  std::vector<std::size_t> starts_;  // byte offset of each line start
};

struct Replacement {
  std::size_t offset, length;
  std::string text;
};

// Which modules each module value's offset belongs to: more than one when a
// YAML alias shares the values.
std::map<std::size_t, std::string> value_owners(const TaskText& t, const Task& task) {
  std::map<std::size_t, std::string> owners;
  for (const Subtask& s : task.subtasks) {
    for (Mode mode : {Mode::Autonomous, Mode::Manual}) {
      if (!s.module(mode)) continue;
      const std::string who = "'" + s.id + "' " + to_string(mode);
      for (const SourceLocation at : {s.module_locations[index_of(mode)].p, s.module_locations[index_of(mode)].cost}) {
        const std::size_t o = t.offset_of(at);
        if (o == std::string::npos) continue;
        if (!owners.emplace(o, who).second) owners[o] += " and " + who;
      }
    }
  }
  return owners;
}

const ModuleEstimate* estimate_of(const std::vector<ModuleEstimate>& modules, const std::string& subtask, Mode mode) {
  auto it = std::find_if(modules.begin(), modules.end(),
                         [&](const ModuleEstimate& m) { return m.subtask == subtask && m.mode == mode; });
  return it == modules.end() ? nullptr : &*it;
}

// The edits that replace the p and cost of every module with an estimate.
std::vector<Replacement> module_edits(const TaskText& t, const Task& task, const std::vector<ModuleEstimate>& modules,
                                      IntoResult& result) {
  std::map<std::size_t, std::string> owners = value_owners(t, task);
  std::vector<Replacement> edits;
  for (const Subtask& s : task.subtasks) {
    for (Mode mode : {Mode::Autonomous, Mode::Manual}) {
      if (!s.module(mode)) continue;
      const ModuleEstimate* est = estimate_of(modules, s.id, mode);
      if (!est || est->n < 1) {
        result.kept.emplace_back(s.id, mode);
        continue;
      }
      const ModuleLocation& where = s.module_locations[index_of(mode)];
      const std::pair<SourceLocation, double> values[2] = {{where.p, s.module(mode)->p},
                                                           {where.cost, s.module(mode)->cost}};
      const double estimates[2] = {est->p, est->cost};
      for (int k = 0; k < 2; ++k) {
        const std::string what = std::string("the ") + (k ? "cost" : "p") + " of subtask '" + s.id + "' " +
                                 to_string(mode) + " module (line " + std::to_string(values[k].first.line) +
                                 ", column " + std::to_string(values[k].first.column) + ")";
        const std::size_t o = t.offset_of(values[k].first);
        if (o == std::string::npos) throw std::runtime_error("cannot locate " + what + " in the task text");
        if (owners[o].find(" and ") != std::string::npos) {
          throw std::runtime_error(what + " is shared by the modules " + owners[o] +
                                   " (a YAML alias): give each module its own values to use --into");
        }
        std::size_t length = 0;
        const std::string token = t.scalar_at(o, length);
        char* end = nullptr;
        const double parsed = token.empty() ? std::nan("") : std::strtod(token.c_str(), &end);
        if (token.empty() || end != token.c_str() + token.size() ||
            !(std::fabs(parsed - values[k].second) <= 1e-12 * std::max(1.0, std::fabs(values[k].second)))) {
          throw std::runtime_error("cannot locate " + what + " in the task text (found '" + token.substr(0, 40) + "')");
        }
        edits.push_back({o, length, json_number(estimates[k])});
      }
      result.replaced.emplace_back(s.id, mode);
    }
  }
  for (const ModuleEstimate& m : modules) {
    const int s = task.subtask_index(m.subtask);
    if (s < 0 || !task.subtasks[s].module(m.mode)) result.unknown.emplace_back(m.subtask, m.mode);
  }
  return edits;
}

// ---- Per-node edge probabilities

// The offset of the quote that closes the quoted scalar opening at `open`; npos if none.
std::size_t quoted_end(const std::string& text, std::size_t open) {
  const char q = text[open];
  for (std::size_t i = open + 1; i < text.size(); ++i) {
    if (q == '"' && text[i] == '\\') {
      ++i;
    } else if (text[i] == q) {
      if (q == '\'' && i + 1 < text.size() && text[i + 1] == '\'') {
        ++i;
      } else {
        return i;
      }
    }
  }
  return std::string::npos;
}

// A flow mapping, found by a scanner that skips nested flow collections,
// quoted scalars and comments (a '#' after white space).
struct FlowMap {
  std::size_t last = 0;          // just after its last significant character before the closing brace
  bool trailing_comma = false;   // that character is a ',' (`{to: X,}`)
  std::vector<std::pair<std::size_t, std::size_t>> entries;  // [begin, end) of each top-level entry
};

// The flow mapping whose '{' is at `open`; nullopt when it does not close.
std::optional<FlowMap> scan_flow_map(const std::string& text, std::size_t open) {
  FlowMap map;
  int depth = 0;
  std::size_t begin = std::string::npos, last = open + 1;
  auto close_entry = [&] {
    if (begin != std::string::npos) map.entries.emplace_back(begin, last);
    begin = std::string::npos;
  };
  for (std::size_t i = open + 1; i < text.size(); ++i) {
    const char c = text[i], before = text[i - 1];
    if (std::strchr(" \t\r\n", c)) continue;
    if (c == '#' && std::strchr(" \t\r\n", before)) {
      i = text.find('\n', i);
      if (i == std::string::npos) return std::nullopt;
      continue;
    }
    if (depth == 0 && (c == '}' || c == ',')) {
      close_entry();
      if (c == '}') {
        map.last = last;
        return map;
      }
      map.trailing_comma = true;
      last = i + 1;
      continue;
    }
    if (depth == 0 && begin == std::string::npos) begin = i;
    map.trailing_comma = false;
    // A quote inside a plain scalar (`it's`) does not open a quoted one.
    if ((c == '"' || c == '\'') && std::strchr(" \t\r\n{[,:", before)) {
      i = quoted_end(text, i);
      if (i == std::string::npos) return std::nullopt;
    } else if (c == '{' || c == '[') {
      ++depth;
    } else if (c == '}' || c == ']') {
      --depth;
    }
    last = i + 1;
  }
  return std::nullopt;
}

// Whether the plain key `key` followed by ':' starts at `o`; then `value` is
// the offset of its value on that line.
bool key_at(const std::string& text, std::size_t o, const std::string& key, std::size_t& value) {
  if (text.compare(o, key.size(), key) != 0) return false;
  std::size_t i = o + key.size();
  while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  if (i >= text.size() || text[i] != ':') return false;
  for (++i; i < text.size() && (text[i] == ' ' || text[i] == '\t');) ++i;
  value = i;
  return true;
}

// The edit that writes `p_text` into the flow-map edge whose '{' is at `o`:
// in place of its `share` entry, else before its closing brace.
Replacement flow_edge_edit(const TaskText& t, std::size_t o, const std::string& p_text, const std::string& what) {
  const std::optional<FlowMap> map = scan_flow_map(t.text(), o);
  if (!map) throw std::runtime_error("cannot find the closing brace of " + what + " in the task text");
  for (const auto& [begin, end] : map->entries) {
    std::size_t value = 0;
    if (key_at(t.text(), begin, "share", value)) return {begin, end - begin, p_text};
  }
  return {map->last, 0, (map->trailing_comma ? " " : ", ") + p_text};
}

// The edit that writes `p_text` into the block-map edge whose first key is at
// `o`: in place of its `share:` entry, else as a line of its own after the
// edge's last line, at the edge's indentation.
Replacement block_edge_edit(const TaskText& t, std::size_t o, const std::string& p_text, const std::string& what) {
  const std::string& text = t.text();
  const std::size_t indent = o - t.line_start(o);
  std::size_t end = t.content_end(o), share = std::string::npos, value = 0;
  if (key_at(text, o, "share", value)) share = o;
  for (std::size_t line = end; (line = text.find('\n', line)) != std::string::npos;) {
    ++line;
    std::size_t first = line;
    while (first < text.size() && text[first] == ' ') ++first;
    if (first >= text.size() || std::strchr("\r\n#", text[first])) continue;  // a blank or comment line
    if (first - line < indent) break;
    if (first - line == indent && key_at(text, first, "share", value)) share = first;
    end = t.content_end(first);
    line = end;
  }
  if (share == std::string::npos) return {end, 0, t.line_ending(end) + std::string(indent, ' ') + p_text};
  key_at(text, share, "share", value);
  std::size_t length = 0;
  if (value >= text.size() || t.scalar_at(value, length).empty()) {
    throw std::runtime_error("cannot locate the share of " + what + " in the task text");
  }
  return {share, value + length - share, p_text};
}

// The per-mode success probability of `node`'s subtask at that node: its
// node estimate, else its module's estimate, else the file's p (nullopt for a
// mode the subtask lacks).
std::array<std::optional<double>, 2> success_at(const Task& task, const Node& node,
                                                const std::vector<ModuleEstimate>& modules,
                                                const std::vector<NodeEstimate>& nodes) {
  const Subtask& s = task.subtasks[static_cast<std::size_t>(node.subtask)];
  std::array<std::optional<double>, 2> p;
  for (Mode mode : {Mode::Autonomous, Mode::Manual}) {
    if (!s.module(mode)) continue;
    auto at = std::find_if(nodes.begin(), nodes.end(), [&](const NodeEstimate& e) {
      return e.node == node.id && e.subtask == s.id && e.mode == mode && e.n >= 1;
    });
    const ModuleEstimate* pooled = estimate_of(modules, s.id, mode);
    p[index_of(mode)] = at != nodes.end() ? at->p : pooled && pooled->n >= 1 ? pooled->p : s.module(mode)->p;
  }
  return p;
}

// One edge given per-mode p, for the check of the written text.
struct PlannedEdge {
  std::size_t node = 0, group = 0, edge = 0;
  std::array<std::optional<double>, 2> p;
};

// `p: {autonomous: a, manual: m}` (only the modes given).
std::string edge_p_text(const std::array<std::optional<double>, 2>& p) {
  std::string text;
  for (Mode mode : {Mode::Autonomous, Mode::Manual}) {
    if (!p[index_of(mode)]) continue;
    text += (text.empty() ? "" : ", ") + std::string(to_string(mode)) + ": " + json_number(*p[index_of(mode)]);
  }
  return "p: {" + text + "}";
}

// The edit of one edge (flow or block map); `seen` holds the edges already
// edited, so that an edge shared through a YAML alias is refused.
Replacement edge_edit(const TaskText& t, const Edge& edge, const std::string& what, const std::string& p_text,
                      std::set<std::size_t>& seen) {
  const std::size_t o = t.offset_of(edge.location);
  const std::string where = what + " (line " + std::to_string(edge.location.line) + ", column " +
                            std::to_string(edge.location.column) + ")";
  const char c = o == std::string::npos ? '\0' : t.text()[o];
  if (!(c == '{' || c == '_' || c == '"' || c == '\'' || std::isalpha(static_cast<unsigned char>(c)))) {
    throw std::runtime_error("cannot locate " + where + " in the task text (a YAML anchor, alias or tag?)");
  }
  if (!seen.insert(o).second) {
    throw std::runtime_error(where + " is shared with another edge (a YAML alias): give each edge its own text");
  }
  return c == '{' ? flow_edge_edit(t, o, p_text, where) : block_edge_edit(t, o, p_text, where);
}

bool has_node_estimate(const Task& task, const Node& node, const std::vector<NodeEstimate>& nodes) {
  return node.subtask >= 0 && std::any_of(nodes.begin(), nodes.end(), [&](const NodeEstimate& e) {
           return e.node == node.id && e.subtask == task.subtasks[static_cast<std::size_t>(node.subtask)].id;
         });
}

// The edits that give every group of a node with node estimates its per-mode
// edge p; groups with their own explicit p are left alone and warned about.
std::vector<Replacement> node_edge_edits(const TaskText& t, const Task& task,
                                         const std::vector<ModuleEstimate>& modules,
                                         const std::vector<NodeEstimate>& nodes, IntoResult& result,
                                         std::vector<PlannedEdge>& planned) {
  for (const NodeEstimate& e : nodes) {
    const int k = task.node_index(e.node);
    if (k < 0 || !has_node_estimate(task, task.nodes[static_cast<std::size_t>(k)], {e})) {
      result.warnings.push_back("the task has no node '" + e.node + "' running subtask '" + e.subtask +
                                "': its node estimate is not written");
    }
  }
  std::vector<Replacement> edits;
  std::set<std::size_t> seen;
  for (std::size_t k = 0; k < task.nodes.size(); ++k) {
    const Node& node = task.nodes[k];
    if (!has_node_estimate(task, node, nodes)) continue;
    const std::array<std::optional<double>, 2> p = success_at(task, node, modules, nodes);
    bool wrote = false;
    for (std::size_t g = 0; g < node.groups.size(); ++g) {
      const Group& group = node.groups[g];
      if (group.explicit_p) {
        result.warnings.push_back("group " + std::to_string(g + 1) + " of node '" + node.id + "' (line " +
                                  std::to_string(group.location.line) +
                                  ") gives its own edge p, the author's transition model: left as it is");
        continue;
      }
      for (std::size_t i = 0; i < group.edges.size(); ++i) {
        PlannedEdge plan{k, g, i, {}};
        for (int m = 0; m < 2; ++m) {
          if (p[m]) plan.p[m] = group.edges[i].share * *p[m];
        }
        const std::string what = "edge " + std::to_string(i + 1) + " of group " + std::to_string(g + 1) +
                                 " of node '" + node.id + "'";
        edits.push_back(edge_edit(t, group.edges[i], what, edge_p_text(plan.p), seen));
        planned.push_back(plan);
      }
      wrote = true;
    }
    if (wrote) result.nodes.push_back(node.id);
  }
  return edits;
}

// The text with the edits made (in offset order) and the header comment on top.
std::string apply_edits(const TaskText& t, std::vector<Replacement> edits, const std::string& header_comment) {
  std::sort(edits.begin(), edits.end(), [](const Replacement& a, const Replacement& b) { return a.offset < b.offset; });
  const std::string& task_text = t.text();
  std::string text;
  std::size_t at = 0;
  if (!header_comment.empty()) {
    if (t.bom()) {
      text += "\xEF\xBB\xBF";
      at = 3;
    }
    text += "# " + header_comment + "\n";
  }
  for (const Replacement& r : edits) {
    if (r.offset < at) throw std::runtime_error("overlapping values in the task text");
    text.append(task_text, at, r.offset - at);
    text += r.text;
    at = r.offset + r.length;
  }
  text.append(task_text, at, std::string::npos);
  return text;
}

// The new file must load and hold exactly the estimates.
void check_written(const std::string& text, const IntoResult& result, const std::vector<ModuleEstimate>& modules,
                   const std::vector<PlannedEdge>& planned) {
  const Task check = parse_task(text, "the --into output");
  for (const auto& [id, mode] : result.replaced) {
    const Module& m = *check.subtasks[check.subtask_index(id)].module(mode);
    const ModuleEstimate* est = estimate_of(modules, id, mode);
    if (m.p != est->p || m.cost != est->cost) {
      throw std::runtime_error("internal error: the rewritten task does not hold the estimates of '" + id + "'");
    }
  }
  for (const PlannedEdge& e : planned) {
    const Node& node = check.nodes.at(e.node);
    const Group& group = node.groups.at(e.group);
    const Edge& edge = group.edges.at(e.edge);
    for (int m = 0; m < 2; ++m) {
      if (group.explicit_p && (!e.p[m] || edge.p[m] == *e.p[m])) continue;
      throw std::runtime_error("internal error: the rewritten task does not hold the edge p of node '" + node.id + "'");
    }
  }
}

}  // namespace

IntoResult write_estimates_into(const std::string& task_text, const Task& task,
                                const std::vector<ModuleEstimate>& modules, const std::string& header_comment,
                                const std::vector<NodeEstimate>& nodes) {
  const TaskText t(task_text);
  IntoResult result;
  std::vector<Replacement> edits = module_edits(t, task, modules, result);
  std::vector<PlannedEdge> planned;
  for (Replacement& r : node_edge_edits(t, task, modules, nodes, result, planned)) edits.push_back(std::move(r));
  std::string text = apply_edits(t, std::move(edits), header_comment);
  check_written(text, result, modules, planned);
  result.text = std::move(text);
  return result;
}

}  // namespace vap::planner
