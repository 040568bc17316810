#include "session/recorder.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <type_traits>
#include <variant>

namespace vap::session {

namespace {

using Json = nlohmann::ordered_json;

// ---- SHA-256 through OpenSSL's libcrypto ----

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new(), &EVP_MD_CTX_free) {
    if (!ctx_ || EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) != 1) {
      throw std::runtime_error("OpenSSL: SHA-256 is not available");
    }
  }
  void update(const void* data, std::size_t size) {
    if (EVP_DigestUpdate(ctx_.get(), data, size) != 1) throw std::runtime_error("OpenSSL: SHA-256 update failed");
  }
  std::string hex() {
    std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
    unsigned int size = 0;
    if (EVP_DigestFinal_ex(ctx_.get(), digest.data(), &size) != 1) {
      throw std::runtime_error("OpenSSL: SHA-256 final failed");
    }
    static const char* digits = "0123456789abcdef";
    std::string out;
    out.reserve(2 * size);
    for (unsigned int i = 0; i < size; ++i) {
      out.push_back(digits[digest[i] >> 4]);
      out.push_back(digits[digest[i] & 0xfu]);
    }
    return out;
  }

 private:
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx_;
};

// ---- the real system calls ----

class PosixSystemCalls final : public SystemCalls {
 public:
  std::int64_t write(int fd, const void* data, std::size_t size) override { return ::write(fd, data, size); }
  int fsync(int fd) override { return ::fsync(fd); }
  int ftruncate(int fd, std::int64_t length) override { return ::ftruncate(fd, static_cast<off_t>(length)); }
  std::optional<std::uint64_t> free_bytes(const std::string& path) override {
    struct statvfs st {};
    if (::statvfs(path.c_str(), &st) != 0) return std::nullopt;
    return static_cast<std::uint64_t>(st.f_bavail) * static_cast<std::uint64_t>(st.f_frsize);
  }
};

std::string errno_text(int err) { return std::strerror(err); }

std::string iso8601_utc(std::chrono::system_clock::time_point when) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(when.time_since_epoch()).count();
  std::time_t seconds = static_cast<std::time_t>(ms / 1000);
  long millis = static_cast<long>(ms % 1000);
  if (millis < 0) {
    millis += 1000;
    seconds -= 1;
  }
  std::tm tm{};
  gmtime_r(&seconds, &tm);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[64];
  std::snprintf(out, sizeof out, "%.*s.%03ldZ", static_cast<int>(n), buf, millis);
  return out;
}

double seconds(std::int64_t us) { return static_cast<double>(us) / 1e6; }

std::string dump_line(const Json& j) {
  // Invalid UTF-8 in a caller's string (a note pasted from anywhere) becomes
  // U+FFFD instead of an exception.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace) + '\n';
}

Json event_json(const char* name, std::int64_t t_us) {
  Json j;
  j["event"] = name;
  j["t"] = seconds(t_us);
  return j;
}

bool fsync_dir(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

// Reads the whole file behind `fd` (from offset 0).
bool read_all(int fd, std::string& out, std::string& error) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    error = errno_text(errno);
    return false;
  }
  out.assign(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::pread(fd, out.data() + done, out.size() - done, static_cast<off_t>(done));
    if (n < 0) {
      if (errno == EINTR) continue;
      error = errno_text(errno);
      return false;
    }
    if (n == 0) break;
    done += static_cast<std::size_t>(n);
  }
  out.resize(done);
  return true;
}

// What a scan of an existing events.jsonl found.
struct Scan {
  std::size_t good_length = 0;  // end of the last complete valid line
  std::uint64_t lines_kept = 0;
  std::uint64_t invalid_kept = 0;
  std::uint64_t lines_dropped = 0;
  int last_trial = 0;
  double last_t = 0.0;
  int open_trial = 0;  // trial_start without trial_end (0: none)
  double open_trial_t = 0.0;
};

Scan scan_events(const std::string& text) {
  Scan scan;
  struct Line {
    std::size_t end;  // one past its '\n'
    bool valid;
    Json json;
  };
  std::vector<Line> lines;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) {
      ++scan.lines_dropped;  // cut: no '\n'
      break;
    }
    Line line{nl + 1, false, Json()};
    line.json = Json::parse(text.begin() + static_cast<std::ptrdiff_t>(pos),
                            text.begin() + static_cast<std::ptrdiff_t>(nl), nullptr, false);
    line.valid = !line.json.is_discarded() && line.json.is_object();
    lines.push_back(std::move(line));
    pos = nl + 1;
  }
  std::size_t keep = lines.size();
  while (keep > 0 && !lines[keep - 1].valid) --keep;
  scan.lines_dropped += lines.size() - keep;
  scan.lines_kept = keep;
  scan.good_length = keep > 0 ? lines[keep - 1].end : 0;
  for (std::size_t i = 0; i < keep; ++i) {
    const Json& j = lines[i].json;
    if (!lines[i].valid) {
      ++scan.invalid_kept;
      continue;
    }
    const auto t = j.find("t");
    const auto ev = j.find("event");
    const auto trial = j.find("trial");
    const bool has_t = t != j.end() && t->is_number();
    if (has_t) scan.last_t = t->get<double>();
    if (ev == j.end() || !ev->is_string() || trial == j.end() || !trial->is_number_integer()) continue;
    const int n = trial->get<int>();
    const std::string name = ev->get<std::string>();
    if (name == "trial_start") {
      scan.last_trial = std::max(scan.last_trial, n);
      scan.open_trial = n;
      scan.open_trial_t = has_t ? t->get<double>() : scan.last_t;
    } else if (name == "trial_end" && n == scan.open_trial) {
      scan.open_trial = 0;
    }
  }
  if (!std::isfinite(scan.last_t) || scan.last_t < 0) scan.last_t = 0.0;
  return scan;
}

// What an existing DIR/session.json says (nothing when there is none).
struct ExistingSession {
  bool found = false;
  std::string subject;
  std::string start;  // "" when absent
  std::string error;  // not a session file: open() refuses it
};

ExistingSession read_existing_session(const std::string& dir) {
  ExistingSession existing;
  const std::string path = dir + "/" + kSessionFile;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return existing;  // a new session (or a new folder)
  existing.found = true;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    existing.error = "cannot read " + path + ": it is not overwritten";
    return existing;
  }
  const Json j = Json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    existing.error = path + " is not a session file (not a JSON object): it is not overwritten";
  } else if (!j.contains("subject") || !j["subject"].is_string()) {
    existing.error = path + " has no \"subject\" string: it is not overwritten";
  } else {
    existing.subject = j["subject"].get<std::string>();
    if (j.contains("start") && j["start"].is_string()) existing.start = j["start"].get<std::string>();
  }
  return existing;
}

bool one_of(const std::string& value, const char* const* begin, const char* const* end) {
  return std::any_of(begin, end, [&](const char* v) { return value == v; });
}

std::string joined(const char* const* begin, const char* const* end) {
  std::string out;
  for (const char* const* v = begin; v != end; ++v) out += (out.empty() ? "" : ", ") + std::string(*v);
  return out;
}

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

}  // namespace

// ---- free functions ----

std::string sha256_hex(std::string_view data) {
  Sha256 sha;
  sha.update(data.data(), data.size());
  return sha.hex();
}

std::optional<std::string> sha256_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  Sha256 sha;
  std::array<char, 65536> buf{};
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    if (n > 0) sha.update(buf.data(), static_cast<std::size_t>(n));
  }
  if (in.bad()) return std::nullopt;
  return sha.hex();
}

std::shared_ptr<SystemCalls> posix_system_calls() { return std::make_shared<PosixSystemCalls>(); }

std::string ResumeReport::summary() const {
  if (!resumed) return "new session";
  std::string s = "resumed: " + std::to_string(lines_kept) + " lines kept";
  if (bytes_dropped > 0) {
    s += ", " + std::to_string(bytes_dropped) + " bytes of " + std::to_string(lines_dropped) +
         (lines_dropped == 1 ? " cut or invalid last line dropped" : " cut or invalid last lines dropped");
  }
  if (invalid_lines_kept > 0) s += ", " + std::to_string(invalid_lines_kept) + " invalid lines left in place";
  if (closed_trial > 0) s += ", trial " + std::to_string(closed_trial) + " closed as aborted";
  char t[32];
  std::snprintf(t, sizeof t, "%.3f", last_t);
  s += "; trials continue after " + std::to_string(last_trial) + ", t after " + t + " s";
  return s;
}

// ---- Recorder ----

Recorder::Recorder(RecorderOptions options) : options_(std::move(options)) {
  if (!options_.clock) options_.clock = [] { return std::chrono::steady_clock::now(); };
  if (!options_.wall_clock) options_.wall_clock = [] { return std::chrono::system_clock::now(); };
  sys_ = options_.system ? options_.system : posix_system_calls();
}

Recorder::~Recorder() { close(); }

bool Recorder::is_open() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return fd_ >= 0;
}

RecorderStatus Recorder::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  RecorderStatus s = status_;
  s.open = fd_ >= 0;
  s.trial = trial_;
  s.in_trial = in_trial_;
  return s;
}

ResumeReport Recorder::resume_report() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return resume_;
}

void Recorder::set_min_free_bytes(std::uint64_t bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  options_.min_free_bytes = bytes;
}

double Recorder::now() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return seconds(now_us_locked());
}

std::int64_t Recorder::now_us_locked() const {
  const auto elapsed = std::chrono::duration_cast<std::chrono::microseconds>(options_.clock() - base_).count();
  const std::int64_t t = std::max<std::int64_t>(offset_us_ + static_cast<std::int64_t>(elapsed), last_t_us_);
  last_t_us_ = t;
  return t;
}

void Recorder::fail_locked(std::string why) {
  if (status_.failed) return;
  status_.failed = true;
  status_.error = std::move(why);
}

void Recorder::anomaly_locked(std::string what) {
  ++status_.anomalies;
  status_.last_anomaly = std::move(what);
}

bool Recorder::write_line_locked(const std::string& line) {
  if (fd_ < 0 || status_.failed) return false;
  if (line.size() > kMaxLineBytes) {
    ++status_.lines_refused;
    status_.last_refusal = "line of " + std::to_string(line.size()) + " bytes refused (the limit is " +
                           std::to_string(kMaxLineBytes) + ")";
    return false;
  }
  if (options_.min_free_bytes > 0) {
    const std::optional<std::uint64_t> free = sys_->free_bytes(dir_);
    if (free && *free < options_.min_free_bytes) {
      fail_locked("disk nearly full: " + std::to_string(*free) + " bytes free");
      sys_->fsync(fd_);  // keep what was written
      return false;
    }
  }
  std::int64_t n = -1;
  int err = 0;
  do {
    n = sys_->write(fd_, line.data(), line.size());
    err = errno;
  } while (n < 0 && err == EINTR);
  if (n == static_cast<std::int64_t>(line.size())) {
    size_ += line.size();
    ++status_.lines_written;
    status_.bytes_written += line.size();
    return true;
  }
  // Never leave half a line: cut the file back to where this line began
  // (also after -1, in case part of it landed anyway).
  std::string why = n < 0 ? "write failed: " + errno_text(err)
                          : "short write: " + std::to_string(n) + " of " + std::to_string(line.size()) +
                                " bytes (file system full or file size limit)";
  if (sys_->ftruncate(fd_, static_cast<std::int64_t>(size_)) != 0) {
    why += "; the partial line could not be removed (" + errno_text(errno) + "), reopening the session repairs it";
  } else {
    sys_->fsync(fd_);
  }
  fail_locked(std::move(why));
  return false;
}

bool Recorder::sync_locked() {
  if (fd_ < 0 || status_.failed) return false;
  if (sys_->fsync(fd_) != 0) {
    fail_locked("fsync failed: " + errno_text(errno));
    return false;
  }
  ++status_.syncs;
  status_.last_sync_t = seconds(last_t_us_);
  return true;
}

bool Recorder::write_session_json_locked(const SessionInfo& info) {
  if (options_.min_free_bytes > 0) {
    const std::optional<std::uint64_t> free = sys_->free_bytes(dir_);
    if (free && *free < options_.min_free_bytes) {
      fail_locked("disk nearly full: " + std::to_string(*free) + " bytes free");
      return false;
    }
  }
  Json j;
  j["format"] = kSessionFormat;
  j["subject"] = info.subject;
  j["condition"] = info.condition;
  j["notes"] = info.notes;
  j["task"] = info.task_name;
  j["task_path"] = info.task_path;
  j["task_sha256"] = info.task_sha256;
  j["station_version"] = info.station_version;
  j["start"] = start_wall_;
  j["topics"] = info.topics_recorded;
  const std::string text = j.dump(2, ' ', false, Json::error_handler_t::replace) + '\n';

  const std::string why = write_file_atomic(dir_ + "/" + kSessionFile, text);
  if (!why.empty()) {
    anomaly_locked("session.json not written: " + why);
    return false;
  }
  return true;
}

bool Recorder::open(const std::string& dir, const SessionInfo& info_in) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    close_locked();
    status_ = RecorderStatus{};
    resume_ = ResumeReport{};
    trial_ = 0;
    in_trial_ = false;
    modules_.clear();
    paused_since_us_.reset();
    size_ = 0;
    dir_ = dir;
    status_.dir = dir;

    auto refuse = [this](std::string why) {
      status_.error = std::move(why);
      if (fd_ >= 0) ::close(fd_);
      fd_ = -1;
      return false;
    };

    const ExistingSession existing = read_existing_session(dir);
    if (!existing.error.empty()) return refuse(existing.error);
    if (existing.found && existing.subject != info_in.subject) {
      return refuse("session folder " + dir + " belongs to subject '" + existing.subject + "', not '" +
                    info_in.subject + "': choose another folder for this subject");
    }
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return refuse("cannot create " + dir + ": " + ec.message());
    if (options_.min_free_bytes > 0) {
      const std::optional<std::uint64_t> free = sys_->free_bytes(dir);
      if (free && *free < options_.min_free_bytes) {
        return refuse("disk nearly full: " + std::to_string(*free) + " bytes free");
      }
    }
    const std::string events_path = dir + "/" + kEventsFile;
    struct stat before {};
    const bool existed = ::stat(events_path.c_str(), &before) == 0;
    fd_ = ::open(events_path.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) return refuse("cannot open " + events_path + ": " + errno_text(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      return refuse(err == EWOULDBLOCK ? "session folder " + dir + " is in use by another recorder"
                                       : "cannot lock " + events_path + ": " + errno_text(err));
    }

    // Repair and learn the time base and the trial numbers.
    std::string text, error;
    if (!read_all(fd_, text, error)) return refuse("cannot read " + events_path + ": " + error);
    const Scan scan = scan_events(text);
    resume_.resumed = !text.empty();
    resume_.lines_kept = scan.lines_kept;
    resume_.invalid_lines_kept = scan.invalid_kept;
    resume_.lines_dropped = scan.lines_dropped;
    resume_.bytes_dropped = text.size() - scan.good_length;
    resume_.last_trial = scan.last_trial;
    resume_.last_t = scan.last_t;
    if (scan.good_length < text.size()) {
      if (sys_->ftruncate(fd_, static_cast<std::int64_t>(scan.good_length)) != 0) {
        return refuse("cannot repair " + events_path + " (truncate): " + errno_text(errno));
      }
      if (sys_->fsync(fd_) != 0) return refuse("cannot repair " + events_path + " (fsync): " + errno_text(errno));
    }
    size_ = scan.good_length;
    offset_us_ = static_cast<std::int64_t>(std::llround(scan.last_t * 1e6));
    last_t_us_ = offset_us_;
    trial_ = scan.last_trial;

    // session.json: a resumed session keeps its start.
    SessionInfo info = info_in;
    if (info.task_sha256.empty() && !info.task_path.empty()) {
      info.task_sha256 = sha256_file(info.task_path).value_or("");
    }
    const std::string now_wall = iso8601_utc(options_.wall_clock());
    start_wall_ = now_wall;
    if (resume_.resumed && !existing.start.empty()) start_wall_ = existing.start;
    if (!write_session_json_locked(info)) {
      return refuse(status_.failed ? status_.error : status_.last_anomaly);
    }
    if (!existed) fsync_dir(dir);
    base_ = options_.clock();  // the new segment's t starts here

    // A trial the crash left open gets its end, then the new segment starts.
    if (scan.open_trial > 0) {
      trial_ = scan.open_trial;
      in_trial_ = true;
      trial_start_us_ = static_cast<std::int64_t>(std::llround(scan.open_trial_t * 1e6));
      if (trial_end_locked(planner::TrialOutcome::Aborted, {})) resume_.closed_trial = scan.open_trial;
      trial_ = scan.last_trial;
    }
    if (resume_.resumed && (resume_.bytes_dropped > 0 || resume_.closed_trial > 0)) {
      note_locked("recorder reopened: " + resume_.summary());
    }
    Json j = event_json("session_start", now_us_locked());
    j["subject"] = info.subject;
    j["condition"] = info.condition;
    j["task"] = info.task_name;
    j["task_sha256"] = info.task_sha256;
    j["wall"] = now_wall;
    if (!write_line_locked(dump_line(j)) || !sync_locked()) {
      const std::string why = status_.error;
      return refuse(why.empty() ? "cannot write session_start" : why);
    }
    return true;
  } catch (const std::exception& e) {
    status_.error = std::string("open failed: ") + e.what();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    return false;
  }
}

void Recorder::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    close_locked();
  } catch (...) {
    // close() must not throw (it runs in the destructor).
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
}

void Recorder::close_locked() {
  if (fd_ < 0) return;
  if (in_trial_ && !status_.failed) {
    note_locked("session closed during trial " + std::to_string(trial_) + ": closed as aborted");
    trial_end_locked(planner::TrialOutcome::Aborted, {});
  }
  if (!status_.failed) {
    sync_locked();
  } else {
    sys_->fsync(fd_);  // keep what was written before the failure
  }
  ::close(fd_);
  fd_ = -1;
  in_trial_ = false;
  modules_.clear();
  paused_since_us_.reset();
}

bool Recorder::update_info(const SessionInfo& info_in) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    if (fd_ < 0 || status_.failed) return false;
    SessionInfo info = info_in;
    if (info.task_sha256.empty() && !info.task_path.empty()) {
      info.task_sha256 = sha256_file(info.task_path).value_or("");
    }
    return write_session_json_locked(info);
  } catch (const std::exception& e) {
    anomaly_locked(std::string("update_info: ") + e.what());
    return false;
  }
}

bool Recorder::trial_start(int level, const std::string& planner,
                           const std::vector<std::pair<std::string, planner::Mode>>& plan) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    if (fd_ < 0 || status_.failed) return false;
    if (in_trial_) {
      anomaly_locked("trial_start while trial " + std::to_string(trial_) + " was open: it was closed as aborted");
      trial_end_locked(planner::TrialOutcome::Aborted, {});
    }
    const std::int64_t t = now_us_locked();
    Json j = event_json("trial_start", t);
    j["trial"] = trial_ + 1;
    j["level"] = level;
    j["planner"] = planner;
    Json modes = Json::object();
    for (const auto& [subtask, mode] : plan) modes[subtask] = planner::to_string(mode);
    j["plan"] = std::move(modes);
    if (!write_line_locked(dump_line(j))) return false;
    ++trial_;
    in_trial_ = true;
    trial_start_us_ = t;
    modules_.clear();
    paused_since_us_.reset();
    return true;
  } catch (const std::exception& e) {
    anomaly_locked(std::string("trial_start: ") + e.what());
    return false;
  }
}

bool Recorder::module_start(const std::string& node, const std::string& subtask, planner::Mode mode) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    if (fd_ < 0 || status_.failed) return false;
    if (!in_trial_) {
      anomaly_locked("module_start " + node + "/" + subtask + " outside a trial: not recorded");
      return false;
    }
    const std::int64_t t = now_us_locked();
    Json j = event_json("module_start", t);
    j["trial"] = trial_;
    j["node"] = node;
    j["subtask"] = subtask;
    j["mode"] = planner::to_string(mode);
    if (!write_line_locked(dump_line(j))) return false;
    if (modules_.size() >= 64) modules_.erase(modules_.begin());
    modules_.push_back(OpenModule{node, subtask, t});
    return true;
  } catch (const std::exception& e) {
    anomaly_locked(std::string("module_start: ") + e.what());
    return false;
  }
}

bool Recorder::module_end(const std::string& node, const std::string& subtask, planner::Mode mode,
                          planner::ModuleOutcome outcome) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    if (fd_ < 0 || status_.failed) return false;
    if (!in_trial_) {
      anomaly_locked("module_end " + node + "/" + subtask + " outside a trial: not recorded");
      return false;
    }
    const std::int64_t t = now_us_locked();
    std::int64_t start = t;
    std::int64_t paused = 0;
    auto it = modules_.end();
    while (it != modules_.begin()) {
      --it;
      if (it->node == node && it->subtask == subtask) break;
    }
    const bool found = !modules_.empty() && it->node == node && it->subtask == subtask;
    if (found) {
      start = it->start_us;
      paused = paused_us_locked(*it, t);
    } else {
      anomaly_locked("module_end " + node + "/" + subtask + " without its module_start: duration 0");
    }
    Json j = event_json("module_end", t);
    j["trial"] = trial_;
    j["node"] = node;
    j["subtask"] = subtask;
    j["mode"] = planner::to_string(mode);
    j["outcome"] = planner::to_string(outcome);
    j["duration"] = seconds(t - start - paused);
    if (!write_line_locked(dump_line(j))) return false;
    if (found) modules_.erase(it);
    return true;
  } catch (const std::exception& e) {
    anomaly_locked(std::string("module_end: ") + e.what());
    return false;
  }
}

bool Recorder::trial_end(planner::TrialOutcome outcome, const std::string& reason) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    return trial_end_locked(outcome, reason);
  } catch (const std::exception& e) {
    anomaly_locked(std::string("trial_end: ") + e.what());
    return false;
  }
}

bool Recorder::trial_end_locked(planner::TrialOutcome outcome, const std::string& reason) {
  if (fd_ < 0 || status_.failed) return false;
  if (!in_trial_) {
    anomaly_locked(std::string("trial_end (") + planner::to_string(outcome) + ") outside a trial: not recorded");
    return false;
  }
  if (!reason.empty()) {
    note_locked("trial " + std::to_string(trial_) + " ended " + planner::to_string(outcome) + ": " + reason);
  }
  const std::int64_t t = now_us_locked();
  Json j = event_json("trial_end", t);
  j["trial"] = trial_;
  j["outcome"] = planner::to_string(outcome);
  j["duration"] = seconds(t - trial_start_us_);
  in_trial_ = false;
  modules_.clear();
  paused_since_us_.reset();
  const bool written = write_line_locked(dump_line(j));
  return written && sync_locked();
}

bool Recorder::level_changed(int level, const std::string& planner) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    if (fd_ < 0 || status_.failed) return false;
    Json j = event_json("level_changed", now_us_locked());
    j["level"] = level;
    j["planner"] = planner;
    return write_line_locked(dump_line(j));
  } catch (const std::exception& e) {
    anomaly_locked(std::string("level_changed: ") + e.what());
    return false;
  }
}

bool Recorder::estop(bool engaged, const std::string& source) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    if (fd_ < 0 || status_.failed) return false;
    if (!one_of(source, std::begin(kEstopSources), std::end(kEstopSources))) {
      anomaly_locked("estop with source '" + source + "' (not one of " +
                     joined(std::begin(kEstopSources), std::end(kEstopSources)) + "): not recorded");
      return false;
    }
    const std::int64_t t = now_us_locked();
    Json j = event_json("estop", t);
    j["engaged"] = engaged;
    j["source"] = source;
    if (!write_line_locked(dump_line(j))) return false;
    if (engaged && in_trial_ && !paused_since_us_) paused_since_us_ = t;
    return true;
  } catch (const std::exception& e) {
    anomaly_locked(std::string("estop: ") + e.what());
    return false;
  }
}

bool Recorder::estop_resolved(int /*trial: the caller's numbering, see the header*/, const std::string& choice) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    if (fd_ < 0 || status_.failed) return false;
    if (!one_of(choice, std::begin(kEstopChoices), std::end(kEstopChoices))) {
      anomaly_locked("estop_resolved with choice '" + choice + "' (not one of " +
                     joined(std::begin(kEstopChoices), std::end(kEstopChoices)) + "): not recorded");
      return false;
    }
    if (!in_trial_) {
      anomaly_locked("estop_resolved (" + choice + ") outside a trial: not recorded");
      return false;
    }
    const std::int64_t t = now_us_locked();
    Json j = event_json("estop_resolved", t);
    j["trial"] = trial_;
    j["choice"] = choice;
    if (!write_line_locked(dump_line(j))) return false;
    end_pause_locked(t);
    return true;
  } catch (const std::exception& e) {
    anomaly_locked(std::string("estop_resolved: ") + e.what());
    return false;
  }
}

std::int64_t Recorder::paused_us_locked(const OpenModule& module, std::int64_t now_us) const {
  std::int64_t paused = module.paused_us;
  if (paused_since_us_) paused += now_us - std::max(*paused_since_us_, module.start_us);
  return paused;
}

void Recorder::end_pause_locked(std::int64_t now_us) {
  if (!paused_since_us_) return;
  for (OpenModule& m : modules_) m.paused_us = paused_us_locked(m, now_us);
  paused_since_us_.reset();
}

bool Recorder::note(const std::string& text) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    return note_locked(text);
  } catch (const std::exception& e) {
    anomaly_locked(std::string("note: ") + e.what());
    return false;
  }
}

bool Recorder::note_locked(const std::string& text) {
  if (fd_ < 0 || status_.failed) return false;
  Json j = event_json("note", now_us_locked());
  j["text"] = text;
  return write_line_locked(dump_line(j));
}

bool Recorder::record(const planner::ExecutiveEvent& event) {
  return std::visit(
      Overloaded{
          [this](const planner::TrialStartEvent& e) { return trial_start(e.level, e.planner, e.plan); },
          [this](const planner::ModuleStartEvent& e) { return module_start(e.node, e.subtask, e.mode); },
          [this](const planner::ModuleEndEvent& e) { return module_end(e.node, e.subtask, e.mode, e.outcome); },
          [this](const planner::TrialEndEvent& e) { return trial_end(e.outcome, e.reason); },
          [this](const planner::LevelChangedEvent& e) { return level_changed(e.level, e.planner); },
      },
      event);
}

}  // namespace vap::session
