// The session recorder (app/session/recorder.hpp): the exact files of
// docs/sessions.md, reopening and repair (and refusing another subject's
// folder), e-stop pauses, the executive's events, limits and failures, crash
// safety under SIGKILL (session_crash_driver), and AsyncRecorder: callers
// never wait for a stuck disk, order and times kept, a bounded queue.
#include "session/recorder.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "planner/executive.hpp"
#include "planner/task_loader.hpp"
#include "session/async_recorder.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using vap::planner::Mode;
using vap::planner::ModuleOutcome;
using vap::planner::TrialOutcome;
using vap::session::Recorder;
using vap::session::RecorderOptions;
using vap::session::SessionInfo;

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/vap-recorder-test-XXXXXX";
    const char* made = ::mkdtemp(tmpl);
    if (made == nullptr) throw std::runtime_error("mkdtemp failed");
    path = made;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string session() const { return (path / "session").string(); }
  std::string events() const { return (path / "session" / "events.jsonl").string(); }
};

// A monotonic and a wall clock the test moves by hand.
struct FakeClocks {
  std::shared_ptr<std::chrono::steady_clock::time_point> now = std::make_shared<std::chrono::steady_clock::time_point>(
      std::chrono::steady_clock::time_point{} + std::chrono::hours(1000));
  void advance(double seconds) {
    *now += std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
  }
  RecorderOptions options() const {
    RecorderOptions o;
    auto n = now;
    o.clock = [n] { return *n; };
    // 2024-05-01T12:00:00Z
    o.wall_clock = [] { return std::chrono::system_clock::time_point{} + std::chrono::seconds(1714564800); };
    return o;
  }
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) {
      out.push_back(text.substr(pos));  // cut line, kept for the checks
      break;
    }
    out.push_back(text.substr(pos, nl - pos));
    pos = nl + 1;
  }
  return out;
}

std::vector<json> events_of(const std::string& path) {
  std::vector<json> out;
  for (const std::string& line : lines_of(read_file(path))) out.push_back(json::parse(line));
  return out;
}

SessionInfo demo_info() {
  SessionInfo info;
  info.subject = "S01";
  info.condition = "vap";
  info.notes = "first session";
  info.task_name = "demo";
  info.station_version = "0.7.0";
  info.topics_recorded = {"/camera/color/image_raw", "/joy"};
  return info;
}

// Every line of docs/sessions.md: exact key set and types. Returns "" when the
// line is valid, else why not.
std::string check_event(const json& j) {
  if (!j.is_object()) return "not an object";
  if (!j.contains("event") || !j["event"].is_string()) return "no event name";
  if (!j.contains("t") || !j["t"].is_number() || j["t"].get<double>() < 0) return "no valid t";
  const std::string name = j["event"];
  auto is_one_of = [](const json& v, std::initializer_list<const char*> values) {
    if (!v.is_string()) return false;
    const std::string s = v;
    return std::any_of(values.begin(), values.end(), [&](const char* x) { return s == x; });
  };
  auto has = [&](const char* key, auto pred) { return j.contains(key) && pred(j[key]); };
  auto str = [](const json& v) { return v.is_string(); };
  auto integer = [](const json& v) { return v.is_number_integer(); };
  auto positive = [](const json& v) { return v.is_number_integer() && v.get<long>() >= 1; };
  auto mode = [&](const json& v) { return is_one_of(v, {"autonomous", "manual"}); };
  auto duration = [](const json& v) { return v.is_number() && v.get<double>() >= 0; };
  std::set<std::string> expected;
  bool ok = true;
  if (name == "session_start") {
    expected = {"subject", "condition", "task", "task_sha256", "wall"};
    ok =
        has("subject", str) && has("condition", str) && has("task", str) && has("task_sha256", str) && has("wall", str);
  } else if (name == "trial_start") {
    expected = {"trial", "level", "planner", "plan"};
    ok = has("trial", positive) && has("level", integer) &&
         has("planner",
             [&](const json& v) {
               return is_one_of(v, {"vap", "vap+", "fixed"});
             }) &&
         has("plan", [&](const json& v) {
           return v.is_object() && std::all_of(v.begin(), v.end(), [&](const json& m) { return mode(m); });
         });
  } else if (name == "module_start") {
    expected = {"trial", "node", "subtask", "mode"};
    ok = has("trial", positive) && has("node", str) && has("subtask", str) && has("mode", mode);
  } else if (name == "module_end") {
    expected = {"trial", "node", "subtask", "mode", "outcome", "duration"};
    ok = has("trial", positive) && has("node", str) && has("subtask", str) && has("mode", mode) &&
         has("outcome",
             [&](const json& v) {
               return is_one_of(v, {"success", "soft_error", "hard_fault"});
             }) &&
         has("duration", duration);
  } else if (name == "trial_end") {
    expected = {"trial", "outcome", "duration"};
    ok = has("trial", positive) &&
         has("outcome",
             [&](const json& v) {
               return is_one_of(v, {"success", "failure", "aborted"});
             }) &&
         has("duration", duration);
  } else if (name == "level_changed") {
    expected = {"level", "planner"};
    ok = has("level", integer) && has("planner", str);
  } else if (name == "estop") {
    expected = {"engaged", "source"};
    ok = has("engaged", [](const json& v) { return v.is_boolean(); }) && has("source", [&](const json& v) {
           return is_one_of(v, {"key", "joystick", "topic", "signal", "api"});
         });
  } else if (name == "estop_resolved") {
    expected = {"trial", "choice"};
    ok = has("trial", positive) && has("choice", [&](const json& v) {
           return is_one_of(v, {"resume", "fail", "abort"});
         });
  } else if (name == "note") {
    expected = {"text"};
    ok = has("text", str);
  } else {
    return "unknown event " + name;
  }
  if (!ok) return "bad fields in " + j.dump();
  expected.insert("event");
  expected.insert("t");
  std::set<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.insert(it.key());
  if (keys != expected) return "wrong key set in " + j.dump();
  return "";
}

// What a whole events.jsonl holds, after checking every line and the order
// rules (t never goes back; trials 1, 2, ... each closed once; module events
// inside their trial).
struct FileCheck {
  std::string error;  // empty: valid
  std::size_t lines = 0;
  std::set<int> ended_trials;
  int last_trial = 0;
};

FileCheck check_file(const std::string& path) {
  FileCheck check;
  const std::string text = read_file(path);
  if (!text.empty() && text.back() != '\n') {
    check.error = "the file does not end with a newline";
    return check;
  }
  double last_t = 0;
  int open_trial = 0;
  for (const std::string& line : lines_of(text)) {
    ++check.lines;
    const json j = json::parse(line, nullptr, false);
    if (j.is_discarded()) {
      check.error = "line " + std::to_string(check.lines) + " is not JSON";
      return check;
    }
    const std::string why = check_event(j);
    if (!why.empty()) {
      check.error = "line " + std::to_string(check.lines) + ": " + why;
      return check;
    }
    const double t = j["t"];
    if (t < last_t) {
      check.error = "line " + std::to_string(check.lines) + ": t goes back";
      return check;
    }
    last_t = t;
    const std::string name = j["event"];
    if (name == "trial_start") {
      if (open_trial != 0 || j["trial"] != check.last_trial + 1) {
        check.error = "line " + std::to_string(check.lines) + ": trial_start out of order";
        return check;
      }
      check.last_trial = open_trial = j["trial"];
    } else if (name == "trial_end" || name == "module_start" || name == "module_end" || name == "estop_resolved") {
      if (j["trial"] != open_trial) {
        check.error = "line " + std::to_string(check.lines) + ": " + name + " outside its trial";
        return check;
      }
      if (name == "trial_end") {
        check.ended_trials.insert(open_trial);
        open_trial = 0;
      }
    }
  }
  return check;
}

// ---------------------------------------------------------------- SHA-256

TEST(RecorderSha256, MatchesTheFips180Vectors) {
  using vap::session::sha256_hex;
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(
      sha256_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlmnopqrs"
                 "mnopqrstnopqrstu"),
      "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  // Padding edges (55, 56, 64 bytes), checked against coreutils sha256sum.
  EXPECT_EQ(sha256_hex(std::string(55, 'a')), "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318");
  EXPECT_EQ(sha256_hex(std::string(56, 'a')), "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
  EXPECT_EQ(sha256_hex(std::string(64, 'a')), "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb");
}

TEST(RecorderSha256, HashesAFileInChunks) {
  TempDir tmp;
  const std::string path = (tmp.path / "big.bin").string();
  std::string data;
  for (int i = 0; i < 200000; ++i) data.push_back(static_cast<char>(i * 7));
  write_file(path, data);
  EXPECT_EQ(vap::session::sha256_file(path), vap::session::sha256_hex(data));
  EXPECT_EQ(vap::session::sha256_file((tmp.path / "missing").string()), std::nullopt);
}

// ------------------------------------------------------------- file contents

TEST(RecorderFiles, ScriptedTrialWritesExactlyTheseLines) {
  TempDir tmp;
  FakeClocks clocks;
  const std::string task_path = (tmp.path / "task.yaml").string();
  write_file(task_path, "abc");
  SessionInfo info = demo_info();
  info.task_path = task_path;
  {
    Recorder rec(clocks.options());
    ASSERT_TRUE(rec.open(tmp.session(), info)) << rec.status().error;
    clocks.advance(1.5);
    EXPECT_TRUE(rec.level_changed(1, "vap"));
    clocks.advance(0.5);
    EXPECT_TRUE(rec.trial_start(1, "vap", {{"xy", Mode::Autonomous}, {"grasp", Mode::Manual}}));
    clocks.advance(0.25);
    EXPECT_TRUE(rec.module_start("n_xy", "xy", Mode::Autonomous));
    clocks.advance(2.75);
    EXPECT_TRUE(rec.module_end("n_xy", "xy", Mode::Autonomous, ModuleOutcome::Success));
    EXPECT_TRUE(rec.module_start("n_grasp", "grasp", Mode::Manual));
    clocks.advance(1.0);
    EXPECT_TRUE(rec.estop(true, "key"));
    EXPECT_TRUE(rec.note("gripper \"slipped\""));
    clocks.advance(0.125);
    EXPECT_TRUE(rec.module_end("n_grasp", "grasp", Mode::Manual, ModuleOutcome::HardFault));
    EXPECT_TRUE(rec.trial_end(TrialOutcome::Failure));
    EXPECT_TRUE(rec.estop(false, "key"));
    const auto st = rec.status();
    EXPECT_FALSE(st.failed);
    EXPECT_EQ(st.lines_written, 11u);
    EXPECT_EQ(st.trial, 1);
    ASSERT_TRUE(st.last_sync_t.has_value());
    EXPECT_DOUBLE_EQ(*st.last_sync_t, 6.125);
    EXPECT_EQ(st.bytes_written, read_file(tmp.events()).size());
    EXPECT_EQ(st.anomalies, 0u);
  }
  const std::string expected =
      R"({"event":"session_start","t":0.0,"subject":"S01","condition":"vap","task":"demo","task_sha256":"ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad","wall":"2024-05-01T12:00:00.000Z"})"
      "\n"
      R"({"event":"level_changed","t":1.5,"level":1,"planner":"vap"})"
      "\n"
      R"({"event":"trial_start","t":2.0,"trial":1,"level":1,"planner":"vap","plan":{"xy":"autonomous","grasp":"manual"}})"
      "\n"
      R"({"event":"module_start","t":2.25,"trial":1,"node":"n_xy","subtask":"xy","mode":"autonomous"})"
      "\n"
      R"({"event":"module_end","t":5.0,"trial":1,"node":"n_xy","subtask":"xy","mode":"autonomous","outcome":"success","duration":2.75})"
      "\n"
      R"({"event":"module_start","t":5.0,"trial":1,"node":"n_grasp","subtask":"grasp","mode":"manual"})"
      "\n"
      R"({"event":"estop","t":6.0,"engaged":true,"source":"key"})"
      "\n"
      R"({"event":"note","t":6.0,"text":"gripper \"slipped\""})"
      "\n"
      // The e-stop at 6.0 paused the grasp: 1.0 s of it ran.
      R"({"event":"module_end","t":6.125,"trial":1,"node":"n_grasp","subtask":"grasp","mode":"manual","outcome":"hard_fault","duration":1.0})"
      "\n"
      R"({"event":"trial_end","t":6.125,"trial":1,"outcome":"failure","duration":4.125})"
      "\n"
      R"({"event":"estop","t":6.125,"engaged":false,"source":"key"})"
      "\n";
  EXPECT_EQ(read_file(tmp.events()), expected);
  const FileCheck check = check_file(tmp.events());
  EXPECT_EQ(check.error, "");
  EXPECT_EQ(check.ended_trials, std::set<int>{1});
}

TEST(RecorderFiles, SessionJsonHasEveryFieldOfSessionsMd) {
  TempDir tmp;
  FakeClocks clocks;
  const std::string task_path = (tmp.path / "task.yaml").string();
  write_file(task_path, "abc");
  SessionInfo info = demo_info();
  info.task_path = task_path;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), info));
  const json j = json::parse(read_file(tmp.session() + "/session.json"));
  const json expected = {{"format", "vap-session/1"},
                         {"subject", "S01"},
                         {"condition", "vap"},
                         {"notes", "first session"},
                         {"task", "demo"},
                         {"task_path", task_path},
                         {"task_sha256", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"},
                         {"station_version", "0.7.0"},
                         {"start", "2024-05-01T12:00:00.000Z"},
                         {"topics", {"/camera/color/image_raw", "/joy"}}};
  EXPECT_EQ(j, expected);
  // A given sha256 is written as given (the station may hash what it loaded).
  info.task_sha256 = "00ff";
  ASSERT_TRUE(rec.update_info(info));
  EXPECT_EQ(json::parse(read_file(tmp.session() + "/session.json"))["task_sha256"], "00ff");
}

TEST(RecorderFiles, UpdateInfoReplacesSessionJsonAtomically) {
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  const std::string path = tmp.session() + "/session.json";
  struct stat before {};
  ASSERT_EQ(::stat(path.c_str(), &before), 0);
  SessionInfo info = demo_info();
  info.notes = "subject wore glasses";
  ASSERT_TRUE(rec.update_info(info));
  struct stat after {};
  ASSERT_EQ(::stat(path.c_str(), &after), 0);
  EXPECT_NE(before.st_ino, after.st_ino) << "rewritten in place, not renamed over";
  const json j = json::parse(read_file(path));
  EXPECT_EQ(j["notes"], "subject wore glasses");
  EXPECT_EQ(j["start"], "2024-05-01T12:00:00.000Z");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(tmp.session())) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"events.jsonl", "session.json"}));
}

TEST(RecorderFiles, InvalidUtf8InANoteBecomesAReplacementCharacter) {
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  EXPECT_TRUE(rec.note("caf\xC3"));
  rec.close();
  const auto events = events_of(tmp.events());
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1]["text"], "caf\xEF\xBF\xBD");
}

// ------------------------------------------------------------------ durations

TEST(RecorderDurations, ComeFromTheMatchingStartAndTheTrialStart) {
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  clocks.advance(10);
  rec.trial_start(0, "fixed", {{"xy", Mode::Manual}});
  clocks.advance(1);
  rec.module_start("n_xy", "xy", Mode::Manual);
  clocks.advance(0.5);
  rec.module_end("n_xy", "xy", Mode::Manual, ModuleOutcome::SoftError);
  rec.module_start("n_xy", "xy", Mode::Manual);  // the retry
  clocks.advance(0.000001);
  rec.module_end("n_xy", "xy", Mode::Manual, ModuleOutcome::Success);
  clocks.advance(3);
  EXPECT_NEAR(rec.now(), 14.500001, 1e-9);
  rec.trial_end(TrialOutcome::Success);
  const auto events = events_of(tmp.events());
  ASSERT_EQ(events.size(), 7u);
  EXPECT_EQ(events[3]["duration"], 0.5);
  EXPECT_EQ(events[5]["duration"], 0.000001);
  EXPECT_EQ(events[6]["duration"], 4.500001);
  EXPECT_EQ(events[6]["t"], 14.500001);
}

TEST(RecorderDurations, EventsOutsideATrialAreCountedNotWritten) {
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  EXPECT_FALSE(rec.module_start("n_xy", "xy", Mode::Manual));
  EXPECT_FALSE(rec.trial_end(TrialOutcome::Success));
  rec.trial_start(0, "fixed", {});
  clocks.advance(2);
  EXPECT_TRUE(rec.module_end("n_xy", "xy", Mode::Manual, ModuleOutcome::Success));  // no start: duration 0
  EXPECT_TRUE(rec.trial_start(0, "fixed", {}));                                     // closes trial 1 as aborted
  const auto st = rec.status();
  EXPECT_EQ(st.anomalies, 4u);
  EXPECT_NE(st.last_anomaly.find("trial 1"), std::string::npos) << st.last_anomaly;
  rec.close();  // closes trial 2 as aborted too
  const auto events = events_of(tmp.events());
  std::vector<std::string> names;
  for (const auto& e : events) names.push_back(e["event"]);
  EXPECT_EQ(names, (std::vector<std::string>{"session_start", "trial_start", "module_end", "trial_end", "trial_start",
                                             "note", "trial_end"}));
  EXPECT_EQ(events[2]["duration"], 0.0);
  EXPECT_EQ(events[3]["outcome"], "aborted");
  EXPECT_EQ(events[6]["trial"], 2);
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

// ----------------------------------------------------------------- reopening

TEST(RecorderReopen, AppendsWithContinuedTimeAndTrialNumbers) {
  TempDir tmp;
  {
    FakeClocks clocks;
    Recorder rec(clocks.options());
    ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
    for (int i = 0; i < 2; ++i) {
      clocks.advance(1);
      rec.trial_start(0, "fixed", {});
      clocks.advance(2);
      rec.trial_end(TrialOutcome::Success);
    }
    EXPECT_DOUBLE_EQ(rec.now(), 6.0);
  }
  const std::string start_before = json::parse(read_file(tmp.session() + "/session.json"))["start"];
  FakeClocks later;  // another process: its clock has nothing to do with the first
  later.advance(12345);
  RecorderOptions options = later.options();
  options.wall_clock = [] { return std::chrono::system_clock::time_point{} + std::chrono::seconds(1714568400); };
  Recorder rec(options);
  SessionInfo info = demo_info();
  info.notes = "after a restart";
  ASSERT_TRUE(rec.open(tmp.session(), info));
  const auto report = rec.resume_report();
  EXPECT_TRUE(report.resumed);
  EXPECT_EQ(report.lines_kept, 5u);
  EXPECT_EQ(report.bytes_dropped, 0u);
  EXPECT_EQ(report.last_trial, 2);
  EXPECT_DOUBLE_EQ(report.last_t, 6.0);
  EXPECT_EQ(report.closed_trial, 0);
  later.advance(0.5);
  rec.trial_start(0, "fixed", {});
  later.advance(1);
  rec.trial_end(TrialOutcome::Aborted);
  rec.close();
  const auto events = events_of(tmp.events());
  ASSERT_EQ(events.size(), 8u);
  EXPECT_EQ(events[5]["event"], "session_start");
  EXPECT_EQ(events[5]["t"], 6.0);
  EXPECT_EQ(events[5]["wall"], "2024-05-01T13:00:00.000Z");
  EXPECT_EQ(events[6]["trial"], 3);
  EXPECT_EQ(events[6]["t"], 6.5);
  EXPECT_EQ(events[7]["t"], 7.5);
  EXPECT_EQ(events[7]["duration"], 1.0);
  const json session = json::parse(read_file(tmp.session() + "/session.json"));
  EXPECT_EQ(session["start"], start_before);  // the session's start stays
  EXPECT_EQ(session["notes"], "after a restart");
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

// A session of two complete lines, then `tail` appended as if a crash cut it.
struct CutCase {
  const char* name;
  std::string tail;
  std::uint64_t lines_dropped;
};

TEST(RecorderReopen, RepairsACutLastLineAtManyCutPoints) {
  const std::string good =
      R"({"event":"session_start","t":0.0,"subject":"S01","condition":"vap","task":"demo","task_sha256":"","wall":"2024-05-01T12:00:00.000Z"})"
      "\n"
      R"({"event":"note","t":3.25,"text":"ok"})"
      "\n";
  const std::string full_note = R"({"event":"note","t":4.0,"text":"caf)"
                                "\xC3\xA9"
                                R"( → 😀"})";
  std::vector<CutCase> cases = {
      {"nothing cut", "", 0},
      {"one byte", "{", 1},
      {"inside a key", R"({"event":"no)", 1},
      {"inside a 2-byte UTF-8 character", full_note.substr(0, full_note.find("\xC3\xA9") + 1), 1},
      {"inside a 4-byte UTF-8 character", full_note.substr(0, full_note.find("😀") + 2), 1},
      {"whole object but no newline", full_note, 1},
      {"NUL bytes after a crash", std::string(4096, '\0'), 1},
      {"invalid UTF-8 line with its newline", full_note.substr(0, full_note.find("\xC3\xA9") + 1) + "\n", 1},
      {"two junk lines", "\x01\x02\n[1,2]\n{\"event\":", 3},
  };
  for (std::size_t cut = 1; cut < full_note.size(); cut += 7) {
    cases.push_back({"prefix", full_note.substr(0, cut), 1});
  }
  for (const CutCase& c : cases) {
    SCOPED_TRACE(std::string(c.name) + " (" + std::to_string(c.tail.size()) + " bytes)");
    TempDir tmp;
    fs::create_directories(tmp.session());
    write_file(tmp.events(), good + c.tail);
    FakeClocks clocks;
    Recorder rec(clocks.options());
    ASSERT_TRUE(rec.open(tmp.session(), demo_info())) << rec.status().error;
    const auto report = rec.resume_report();
    EXPECT_EQ(report.bytes_dropped, c.tail.size());
    EXPECT_EQ(report.lines_dropped, c.lines_dropped);
    EXPECT_EQ(report.lines_kept, 2u);
    EXPECT_DOUBLE_EQ(report.last_t, 3.25);
    clocks.advance(1);
    rec.note("after");
    rec.close();
    const std::string text = read_file(tmp.events());
    ASSERT_EQ(text.substr(0, good.size()), good);
    const auto events = events_of(tmp.events());
    const std::size_t repaired = c.tail.empty() ? 0 : 1;
    ASSERT_EQ(events.size(), 4u + repaired);
    if (repaired) {
      EXPECT_EQ(events[2]["event"], "note");
      EXPECT_NE(events[2]["text"].get<std::string>().find(std::to_string(c.tail.size()) + " bytes"), std::string::npos)
          << events[2]["text"];
    }
    EXPECT_EQ(events[2 + repaired]["event"], "session_start");
    EXPECT_EQ(events[3 + repaired]["t"], 4.25);
    EXPECT_EQ(check_file(tmp.events()).error, "");
  }
}

TEST(RecorderReopen, AFileOfOnlyAPartialLineIsEmptiedThenWritten) {
  TempDir tmp;
  fs::create_directories(tmp.session());
  const std::string partial = R"({"event":"session_start","t":0.0,"subj)";
  write_file(tmp.events(), partial);
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  const auto report = rec.resume_report();
  EXPECT_TRUE(report.resumed);
  EXPECT_EQ(report.lines_kept, 0u);
  EXPECT_EQ(report.bytes_dropped, partial.size());
  EXPECT_EQ(report.last_trial, 0);
  rec.trial_start(0, "fixed", {});
  rec.close();
  const auto events = events_of(tmp.events());
  ASSERT_EQ(events.size(), 5u);  // note, session_start, trial_start, note, trial_end
  EXPECT_EQ(events[1]["event"], "session_start");
  EXPECT_EQ(events[2]["trial"], 1);
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

TEST(RecorderReopen, ClosesATrialTheCrashLeftOpen) {
  TempDir tmp;
  fs::create_directories(tmp.session());
  write_file(tmp.events(), R"({"event":"trial_start","t":1.0,"trial":4,"level":0,"planner":"fixed","plan":{}})"
                           "\n"
                           R"({"event":"module_start","t":2.5,"trial":4,"node":"n","subtask":"s","mode":"manual"})"
                           "\n"
                           R"({"event":"module_end","t":3.0,"tri)");
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  const auto report = rec.resume_report();
  EXPECT_EQ(report.closed_trial, 4);
  EXPECT_EQ(report.last_trial, 4);
  EXPECT_NE(report.summary().find("trial 4 closed as aborted"), std::string::npos) << report.summary();
  rec.trial_start(0, "fixed", {});
  rec.trial_end(TrialOutcome::Success);
  rec.close();
  const auto events = events_of(tmp.events());
  ASSERT_EQ(events.size(), 7u);
  EXPECT_EQ(events[2], json::parse(R"({"event":"trial_end","t":2.5,"trial":4,"outcome":"aborted","duration":1.5})"));
  EXPECT_EQ(events[3]["event"], "note");
  EXPECT_EQ(events[4]["event"], "session_start");
  EXPECT_EQ(events[5]["trial"], 5);
}

TEST(RecorderReopen, ASecondRecorderOnTheSameFolderIsRefused) {
  TempDir tmp;
  Recorder first;
  ASSERT_TRUE(first.open(tmp.session(), demo_info()));
  Recorder second;
  EXPECT_FALSE(second.open(tmp.session(), demo_info()));
  EXPECT_NE(second.status().error.find("in use"), std::string::npos) << second.status().error;
  EXPECT_FALSE(second.note("x"));
  first.close();
  EXPECT_TRUE(second.open(tmp.session(), demo_info()));
}

TEST(RecorderReopen, AFolderOfAnotherSubjectIsRefusedAndUntouched) {
  TempDir tmp;
  {
    Recorder rec;
    ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
    rec.trial_start(0, "fixed", {});  // left open: a reopen would close it
  }
  const std::string session_before = read_file(tmp.session() + "/session.json");
  const std::string events_before = read_file(tmp.events());
  SessionInfo other = demo_info();
  other.subject = "S02";
  Recorder rec;
  EXPECT_FALSE(rec.open(tmp.session(), other));
  EXPECT_EQ(rec.status().error, "session folder " + tmp.session() +
                                    " belongs to subject 'S01', not 'S02': choose another folder for this subject");
  EXPECT_FALSE(rec.is_open());
  EXPECT_FALSE(rec.note("x"));
  EXPECT_EQ(read_file(tmp.session() + "/session.json"), session_before);
  EXPECT_EQ(read_file(tmp.events()), events_before);
  // The same subject resumes.
  ASSERT_TRUE(rec.open(tmp.session(), demo_info())) << rec.status().error;
  EXPECT_TRUE(rec.resume_report().resumed);
}

TEST(RecorderReopen, AFolderWithAForeignSessionJsonIsRefused) {
  TempDir tmp;
  fs::create_directories(tmp.session());
  for (const char* text : {"{half", "[1, 2]", R"({"format": "vap-session/1", "subject": 7})"}) {
    write_file(tmp.session() + "/session.json", text);
    Recorder rec;
    EXPECT_FALSE(rec.open(tmp.session(), demo_info())) << text;
    EXPECT_NE(rec.status().error.find(tmp.session() + "/session.json"), std::string::npos) << rec.status().error;
    EXPECT_NE(rec.status().error.find("it is not overwritten"), std::string::npos) << rec.status().error;
    EXPECT_EQ(read_file(tmp.session() + "/session.json"), text);
    EXPECT_FALSE(fs::exists(tmp.events()));
  }
}

// ----------------------------------------------------------- e-stops

TEST(RecorderEstop, PausedTimeIsNotPartOfTheModuleDuration) {
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  rec.trial_start(1, "vap", {{"xy", Mode::Autonomous}});
  rec.module_start("n_xy", "xy", Mode::Autonomous);  // t 0
  clocks.advance(2);
  EXPECT_TRUE(rec.estop(true, "joystick"));  // t 2: paused
  clocks.advance(3);
  EXPECT_TRUE(rec.estop(false, "key"));  // t 5: reset, still paused until the choice
  clocks.advance(1);
  EXPECT_TRUE(rec.estop(true, "topic"));         // t 6: a second engage changes nothing
  EXPECT_TRUE(rec.estop_resolved(7, "resume"));  // t 6: 4 s paused
  clocks.advance(1.5);
  EXPECT_TRUE(rec.module_end("n_xy", "xy", Mode::Autonomous, ModuleOutcome::Success));  // t 7.5: ran 3.5 s
  rec.module_start("n_g", "grasp", Mode::Manual);                                       // t 7.5
  clocks.advance(1);
  rec.estop(true, "signal");  // t 8.5
  clocks.advance(2);
  rec.module_start("n_y", "yaw", Mode::Manual);  // t 10.5, while paused
  clocks.advance(0.5);
  EXPECT_TRUE(rec.estop_resolved(1, "fail"));                          // t 11
  rec.module_end("n_y", "yaw", Mode::Manual, ModuleOutcome::Success);  // ran 0 s
  clocks.advance(0.25);
  rec.module_end("n_g", "grasp", Mode::Manual, ModuleOutcome::HardFault);  // t 11.25: ran 1.25 s
  rec.trial_end(TrialOutcome::Failure);
  clocks.advance(1);
  rec.estop(true, "api");  // outside a trial: pauses nothing
  rec.trial_start(1, "vap", {});
  rec.module_start("n_xy", "xy", Mode::Manual);
  clocks.advance(2);
  rec.module_end("n_xy", "xy", Mode::Manual, ModuleOutcome::Success);
  rec.close();
  std::vector<json> ends, resolved;
  for (const json& e : events_of(tmp.events())) {
    if (e["event"] == "module_end") ends.push_back(e);
    if (e["event"] == "estop_resolved") resolved.push_back(e);
  }
  ASSERT_EQ(ends.size(), 4u);
  EXPECT_EQ(ends[0]["duration"], 3.5);
  EXPECT_EQ(ends[1]["duration"], 0.0);
  EXPECT_EQ(ends[2]["duration"], 1.25);
  EXPECT_EQ(ends[3]["duration"], 2.0);
  ASSERT_EQ(resolved.size(), 2u);
  EXPECT_EQ(resolved[0], json::parse(R"({"event":"estop_resolved","t":6.0,"trial":1,"choice":"resume"})"));
  EXPECT_EQ(resolved[1]["choice"], "fail");
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

TEST(RecorderEstop, UnknownSourcesAndChoicesAreRefused) {
  TempDir tmp;
  Recorder rec;
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  EXPECT_FALSE(rec.estop(true, "pedal"));
  EXPECT_EQ(rec.status().last_anomaly,
            "estop with source 'pedal' (not one of key, joystick, topic, signal, api): "
            "not recorded");
  EXPECT_FALSE(rec.estop_resolved(1, "resume"));
  EXPECT_EQ(rec.status().last_anomaly, "estop_resolved (resume) outside a trial: not recorded");
  rec.trial_start(0, "fixed", {});
  EXPECT_FALSE(rec.estop_resolved(1, "retry"));
  EXPECT_EQ(rec.status().last_anomaly,
            "estop_resolved with choice 'retry' (not one of resume, fail, abort): "
            "not recorded");
  EXPECT_EQ(rec.status().anomalies, 3u);
  EXPECT_FALSE(rec.status().failed);
  rec.close();
  for (const json& e : events_of(tmp.events())) {
    EXPECT_NE(e["event"], "estop");
    EXPECT_NE(e["event"], "estop_resolved");
  }
}

// ----------------------------------------------------------- AsyncRecorder

// The worker's before_request hook: holds every request until released,
// standing for a disk that does not answer.
struct Gate {
  std::mutex mutex;
  std::condition_variable changed;
  bool released = false;
  int entered = 0;
  void pass() {
    std::unique_lock<std::mutex> lock(mutex);
    ++entered;
    changed.notify_all();
    changed.wait(lock, [this] { return released; });
  }
  void wait_entered(int n) {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait(lock, [&] { return entered >= n; });
  }
  int entered_count() {
    std::lock_guard<std::mutex> lock(mutex);
    return entered;
  }
  void release() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      released = true;
    }
    changed.notify_all();
  }
};

// Releases the gate when a test ends early, so that the recorder's
// destructor (which drains the queue) does not wait for ever. Declare it
// after the recorder: it is destroyed first.
struct ReleaseAtExit {
  Gate& gate;
  ~ReleaseAtExit() { gate.release(); }
};

vap::session::AsyncRecorderOptions gated_options(const FakeClocks& clocks, Gate& gate, std::size_t capacity = 4096) {
  vap::session::AsyncRecorderOptions o;
  o.recorder = clocks.options();
  o.capacity = capacity;
  o.before_request = [&gate] { gate.pass(); };
  return o;
}

TEST(AsyncRecorder, CallsReturnWhileTheDiskIsStuckAndEventsKeepTheirOrderAndTimes) {
  using namespace vap::planner;
  TempDir tmp;
  FakeClocks clocks;
  Gate gate;
  vap::session::AsyncRecorder rec(gated_options(clocks, gate));
  ReleaseAtExit release{gate};
  rec.open(tmp.session(), demo_info());
  gate.wait_entered(1);  // the worker holds the open in the hook
  EXPECT_TRUE(rec.status().opening);
  rec.record(TrialStartEvent{9, 1, "vap", {{"xy", Mode::Autonomous}}});
  rec.record(ModuleStartEvent{9, "n_xy", "xy", Mode::Autonomous});
  clocks.advance(1);
  rec.estop(true, "key");
  clocks.advance(2);
  rec.estop(false, "key");
  rec.estop_resolved(9, "resume");
  clocks.advance(0.5);
  rec.record(ModuleEndEvent{9, "n_xy", "xy", Mode::Autonomous, ModuleOutcome::Success});
  rec.record(TrialEndEvent{9, TrialOutcome::Success, ""});
  rec.note("done");
  // Every call above returned while the worker was still held in the hook.
  const auto held = rec.status();
  EXPECT_EQ(gate.entered_count(), 1);
  EXPECT_EQ(held.queued, 8u);
  EXPECT_EQ(held.lines_written, 0u);
  EXPECT_FALSE(held.open);
  EXPECT_TRUE(held.opening);
  EXPECT_FALSE(fs::exists(tmp.events()));
  clocks.advance(100);  // the disk answers much later: the times stay those of the calls
  gate.release();
  rec.flush();
  const auto st = rec.status();
  EXPECT_TRUE(st.open);
  EXPECT_FALSE(st.opening);
  EXPECT_EQ(st.open_error, "");
  EXPECT_EQ(st.queued, 0u);
  EXPECT_EQ(st.lines_written, 9u);
  EXPECT_EQ(st.trial, 1);
  std::vector<std::string> names;
  std::vector<double> times;
  for (const json& e : events_of(tmp.events())) {
    names.push_back(e["event"]);
    times.push_back(e["t"]);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"session_start", "trial_start", "module_start", "estop", "estop",
                                             "estop_resolved", "module_end", "trial_end", "note"}));
  EXPECT_EQ(times, (std::vector<double>{0, 0, 0, 1, 3, 3, 3.5, 3.5, 3.5}));
  EXPECT_EQ(events_of(tmp.events())[6]["duration"], 1.5);  // 3.5 s less the 2 s the e-stop held it
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

TEST(AsyncRecorder, AFullQueueDropsNotesAndWaitsWithEverythingElse) {
  TempDir tmp;
  FakeClocks clocks;
  Gate gate;
  vap::session::AsyncRecorder rec(gated_options(clocks, gate, 2));
  ReleaseAtExit release{gate};
  rec.open(tmp.session(), demo_info());
  gate.wait_entered(1);
  rec.record(vap::planner::TrialStartEvent{1, 0, "fixed", {}});
  rec.note("first");  // the queue holds two requests: this one is its second
  for (int i = 0; i < 3; ++i) rec.note("dropped");
  EXPECT_EQ(rec.status().notes_dropped, 3u);
  std::atomic<bool> returned{false};
  std::thread caller([&] {
    rec.record(vap::planner::TrialEndEvent{1, TrialOutcome::Success, ""});  // never dropped: waits for room
    returned = true;
  });
  while (rec.status().waits_for_room == 0) std::this_thread::yield();
  EXPECT_FALSE(returned);  // the gate is still closed: no room can have been made
  gate.release();
  caller.join();
  rec.flush();
  std::vector<std::string> names;
  for (const json& e : events_of(tmp.events())) names.push_back(e["event"]);
  EXPECT_EQ(names, (std::vector<std::string>{"session_start", "trial_start", "note", "trial_end"}));
  EXPECT_EQ(events_of(tmp.events())[2]["text"], "first");
  EXPECT_EQ(rec.status().notes_dropped, 3u);
  EXPECT_EQ(rec.status().waits_for_room, 1u);
}

TEST(AsyncRecorder, ReportsAFailedOpenAndTheDestructorDrainsAndCloses) {
  TempDir tmp;
  {
    Recorder first;
    ASSERT_TRUE(first.open(tmp.session(), demo_info()));
  }
  SessionInfo other = demo_info();
  other.subject = "S02";
  {
    vap::session::AsyncRecorder rec;
    rec.open(tmp.session(), other);
    rec.note("never written");
    rec.flush();
    const auto st = rec.status();
    EXPECT_FALSE(st.open);
    EXPECT_FALSE(st.opening);
    EXPECT_EQ(st.open_error, "session folder " + tmp.session() +
                                 " belongs to subject 'S01', not 'S02': choose another folder for this subject");
    rec.open(tmp.session(), demo_info());
    rec.record(vap::planner::TrialStartEvent{1, 0, "fixed", {}});
    rec.record(vap::planner::ModuleStartEvent{1, "n_xy", "xy", Mode::Manual});
  }  // no flush, no close: the destructor carries both out and closes the trial
  std::vector<std::string> names;
  for (const json& e : events_of(tmp.events())) names.push_back(e["event"]);
  EXPECT_EQ(names, (std::vector<std::string>{"session_start", "session_start", "trial_start", "module_start", "note",
                                             "trial_end"}));
  EXPECT_EQ(events_of(tmp.events()).back()["outcome"], "aborted");
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

// ----------------------------------------------------------- the executive

TEST(RecorderExecutive, RecordsATrialWithASoftErrorAndAHardFault) {
  using namespace vap::planner;
  const Task task = load_task_file(std::string(VAP_RESOURCES_DIR) + "/tasks/bin-picking-uncluttered-trial2.yaml");
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  std::vector<std::string> names;
  std::vector<int> executive_trials;
  auto drain = [&](Executive& x) {
    for (const ExecutiveEvent& e : x.take_events()) {
      names.push_back(event_name(e));
      std::visit(
          [&](const auto& ev) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(ev)>, LevelChangedEvent>) {
              executive_trials.push_back(ev.trial);
            }
          },
          e);
      EXPECT_TRUE(rec.record(e)) << event_name(e) << ": " << rec.status().error << rec.status().last_anomaly;
      clocks.advance(1.0);
    }
  };

  auto run_trial = [&](Executive& x, bool with_faults) {
    x.start_trial();
    drain(x);
    int step = 0;
    while (x.state().phase == Phase::Running || x.state().phase == Phase::Branch) {
      if (with_faults && step == 0) {
        x.soft_error();
      } else if (with_faults && step == 2) {
        x.hard_fault();
      } else {
        x.success(x.state().phase == Phase::Branch ? std::optional<int>(0) : std::nullopt);
      }
      drain(x);
      ASSERT_LT(++step, 100);
    }
  };

  {
    Executive x(task);
    x.set_plan(all_manual_plan(task), PlanInfo{0, "fixed"});
    drain(x);
    run_trial(x, true);
    EXPECT_EQ(x.state().outcome, TrialOutcome::Success);
  }
  {
    // The task is reloaded: a new executive numbers its trials from 1 again.
    Executive x(task);
    x.set_plan(plan_with_autonomous(task, task.switchable()), PlanInfo{5, "vap"});
    drain(x);
    run_trial(x, false);
  }
  rec.close();
  EXPECT_EQ(rec.status().anomalies, 0u) << rec.status().last_anomaly;

  const auto events = events_of(tmp.events());
  ASSERT_EQ(events.size(), names.size() + 1);
  EXPECT_EQ(events[0]["event"], "session_start");
  std::vector<std::string> outcomes;
  std::size_t k = 0;
  for (std::size_t i = 1; i < events.size(); ++i) {
    const json& e = events[i];
    SCOPED_TRACE(e.dump());
    EXPECT_EQ(e["event"], names[i - 1]);
    EXPECT_EQ(e["t"], static_cast<double>(i - 1));  // one second per event
    if (e["event"] != "level_changed") {
      // Executive numbering 1, then 1 again; the recorder's 1, then 2.
      const int executive_trial = executive_trials[k++];
      EXPECT_EQ(executive_trial, 1);
    }
    if (e["event"] == "module_end") {
      outcomes.push_back(e["outcome"]);
      EXPECT_EQ(e["duration"], 1.0);
      EXPECT_EQ(e["mode"], e["trial"] == 1 ? "manual" : "autonomous");
    }
    if (e["event"] == "trial_start") {
      EXPECT_EQ(e["plan"].size(), task.subtasks.size());
    }
  }
  // Trial 1: soft error, success, hard fault (back to S), then five successes.
  ASSERT_GE(outcomes.size(), 8u);
  EXPECT_EQ(std::vector<std::string>(outcomes.begin(), outcomes.begin() + 3),
            (std::vector<std::string>{"soft_error", "success", "hard_fault"}));
  std::vector<json> trial_starts, trial_ends, level_changes;
  for (const json& e : events) {
    if (e["event"] == "trial_start") trial_starts.push_back(e);
    if (e["event"] == "trial_end") trial_ends.push_back(e);
    if (e["event"] == "level_changed") level_changes.push_back(e);
  }
  ASSERT_EQ(trial_starts.size(), 2u);
  ASSERT_EQ(trial_ends.size(), 2u);
  EXPECT_EQ(trial_starts[0]["trial"], 1);
  EXPECT_EQ(trial_starts[1]["trial"], 2);
  EXPECT_EQ(trial_starts[0]["level"], 0);
  EXPECT_EQ(trial_starts[0]["planner"], "fixed");
  EXPECT_EQ(trial_starts[1]["level"], 5);
  EXPECT_EQ(trial_starts[1]["plan"]["grasp"], "autonomous");
  EXPECT_EQ(trial_ends[0]["outcome"], "success");
  EXPECT_EQ(trial_ends[0]["trial"], 1);
  EXPECT_EQ(trial_ends[1]["trial"], 2);
  // The trial's duration: from its trial_start to its trial_end.
  EXPECT_EQ(trial_ends[0]["duration"], trial_ends[0]["t"].get<double>() - trial_starts[0]["t"].get<double>());
  ASSERT_EQ(level_changes.size(), 2u);
  EXPECT_EQ(level_changes[1], json::parse(R"({"event":"level_changed","t":)" + level_changes[1]["t"].dump() +
                                          R"(,"level":5,"planner":"vap"})"));
  // Every module event carries its trial's (recorder) number.
  int current = 0;
  for (const json& e : events) {
    if (e["event"] == "trial_start") current = e["trial"];
    if (e["event"] == "module_start" || e["event"] == "module_end") {
      EXPECT_EQ(e["trial"], current);
    }
  }
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

// ----------------------------------------------------------------- limits

TEST(RecorderLimits, AGiantNoteIsRefusedNotTruncated) {
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  const std::string before = read_file(tmp.events());
  EXPECT_FALSE(rec.note(std::string(70000, 'x')));
  // The limit counts the whole line: a note that just fits, and one byte more.
  const std::size_t overhead = std::string(R"({"event":"note","t":0.0,"text":""})").size() + 1;
  EXPECT_FALSE(rec.note(std::string(vap::session::kMaxLineBytes - overhead + 1, 'y')));
  EXPECT_EQ(read_file(tmp.events()), before);
  auto st = rec.status();
  EXPECT_FALSE(st.failed);
  EXPECT_EQ(st.lines_refused, 2u);
  EXPECT_NE(st.last_refusal.find("65537 bytes refused"), std::string::npos) << st.last_refusal;
  EXPECT_TRUE(rec.note(std::string(vap::session::kMaxLineBytes - overhead, 'y')));
  EXPECT_TRUE(rec.note("still recording"));
  rec.close();
  const std::string text = read_file(tmp.events());
  EXPECT_EQ(lines_of(text)[1].size() + 1, vap::session::kMaxLineBytes);
  EXPECT_EQ(check_file(tmp.events()).error, "");
}

TEST(RecorderLimits, TheFreeSpaceGuardStopsRecordingCleanly) {
  TempDir tmp;
  FakeClocks clocks;
  Recorder rec(clocks.options());
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  rec.trial_start(0, "fixed", {});
  rec.module_start("n", "s", Mode::Manual);
  const std::string before = read_file(tmp.events());
  rec.set_min_free_bytes(std::uint64_t{1} << 62);  // 4 EiB
  EXPECT_FALSE(rec.module_end("n", "s", Mode::Manual, ModuleOutcome::Success));
  const auto st = rec.status();
  EXPECT_TRUE(st.failed);
  EXPECT_EQ(st.error.rfind("disk nearly full: ", 0), 0u) << st.error;
  EXPECT_NE(st.error.find(" bytes free"), std::string::npos);
  EXPECT_FALSE(rec.trial_end(TrialOutcome::Success));
  EXPECT_FALSE(rec.note("nothing more"));
  rec.close();
  EXPECT_EQ(read_file(tmp.events()), before);
  // The file is valid (the open trial is closed by the next reopen).
  EXPECT_EQ(check_file(tmp.events()).error, "");

  // Opening on a nearly full disk is refused before anything is written.
  TempDir other;
  RecorderOptions options = clocks.options();
  options.min_free_bytes = std::uint64_t{1} << 62;
  Recorder full(options);
  EXPECT_FALSE(full.open(other.session(), demo_info()));
  EXPECT_EQ(full.status().error.rfind("disk nearly full: ", 0), 0u) << full.status().error;
  EXPECT_FALSE(fs::exists(other.events()));
}

// --------------------------------------------------------------- failures

// The real system calls, until told to fail.
struct FlakySystem : vap::session::SystemCalls {
  std::shared_ptr<vap::session::SystemCalls> real = vap::session::posix_system_calls();
  std::int64_t write_budget = -1;  // bytes still allowed; -1: no limit
  int write_errno = ENOSPC;
  bool fail_fsync = false;
  std::int64_t write(int fd, const void* data, std::size_t size) override {
    if (write_budget < 0) return real->write(fd, data, size);
    if (write_budget == 0) {
      errno = write_errno;
      return -1;
    }
    const std::size_t n = std::min(size, static_cast<std::size_t>(write_budget));
    write_budget -= static_cast<std::int64_t>(n);
    return real->write(fd, data, n);
  }
  int fsync(int fd) override {
    if (fail_fsync) {
      errno = EIO;
      return -1;
    }
    return real->fsync(fd);
  }
  int ftruncate(int fd, std::int64_t length) override { return real->ftruncate(fd, length); }
  std::optional<std::uint64_t> free_bytes(const std::string& path) override { return real->free_bytes(path); }
};

TEST(RecorderFailures, AShortWriteIsUndoneAndStopsRecording) {
  TempDir tmp;
  FakeClocks clocks;
  auto flaky = std::make_shared<FlakySystem>();
  RecorderOptions options = clocks.options();
  options.system = flaky;
  Recorder rec(options);
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  rec.trial_start(0, "fixed", {});
  const std::string before = read_file(tmp.events());
  flaky->write_budget = 20;  // the next line gets 20 bytes in, then ENOSPC
  EXPECT_FALSE(rec.module_start("n_xy", "xy", Mode::Manual));
  auto st = rec.status();
  EXPECT_TRUE(st.failed);
  EXPECT_EQ(st.error.rfind("short write: 20 of ", 0), 0u) << st.error;
  EXPECT_EQ(read_file(tmp.events()), before) << "half a line was left in the file";
  EXPECT_FALSE(rec.trial_end(TrialOutcome::Success));
  EXPECT_EQ(read_file(tmp.events()), before);
  rec.close();
  EXPECT_EQ(check_file(tmp.events()).error, "");
  // Nothing to repair on reopen.
  Recorder again(clocks.options());
  ASSERT_TRUE(again.open(tmp.session(), demo_info()));
  EXPECT_EQ(again.resume_report().bytes_dropped, 0u);
  EXPECT_EQ(again.resume_report().closed_trial, 1);
}

TEST(RecorderFailures, AFailedWriteOrSyncIsReportedWithItsError) {
  TempDir tmp;
  FakeClocks clocks;
  auto flaky = std::make_shared<FlakySystem>();
  RecorderOptions options = clocks.options();
  options.system = flaky;
  {
    Recorder rec(options);
    ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
    flaky->write_budget = 0;
    flaky->write_errno = EIO;
    EXPECT_FALSE(rec.estop(true, "api"));
    EXPECT_EQ(rec.status().error, "write failed: " + std::string(std::strerror(EIO)));
  }
  flaky->write_budget = -1;
  {
    Recorder rec(options);
    ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
    rec.trial_start(0, "fixed", {});
    flaky->fail_fsync = true;
    EXPECT_FALSE(rec.trial_end(TrialOutcome::Success));  // written, but not synced
    const auto st = rec.status();
    EXPECT_TRUE(st.failed);
    EXPECT_EQ(st.error.rfind("fsync failed", 0), 0u) << st.error;
    EXPECT_FALSE(rec.note("after"));
  }
  flaky->fail_fsync = false;
  const FileCheck check = check_file(tmp.events());
  EXPECT_EQ(check.error, "");
  EXPECT_EQ(check.ended_trials, std::set<int>{1});
}

// ------------------------------------------------------- real processes

struct Child {
  pid_t pid = -1;
  int out = -1;  // its stdout
};

Child spawn_driver(const std::vector<std::string>& args) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) throw std::runtime_error("pipe");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], 1);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[1]);
  std::vector<std::string> all = {VAP_SESSION_CRASH_DRIVER_EXE};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  Child child;
  const int rc = ::posix_spawn(&child.pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fds[1]);
  if (rc != 0) {
    ::close(pipe_fds[0]);
    throw std::runtime_error("posix_spawn failed");
  }
  child.out = pipe_fds[0];
  return child;
}

// Reads the child's stdout until `deadline` (or its end); true at EOF.
bool read_until(int fd, std::string& out, std::chrono::steady_clock::time_point deadline) {
  char buf[4096];
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    const int timeout = deadline == std::chrono::steady_clock::time_point::max()
                            ? -1
                            : static_cast<int>(std::max<long>(0, left.count()));
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return true;
    out.append(buf, static_cast<std::size_t>(n));
  }
}

TEST(RecorderFailures, AFileSizeLimitCutsAWriteInARealProcess) {
  TempDir tmp;
  Child child = spawn_driver({tmp.session(), "3", "--file-size-limit", "40000"});
  std::string out;
  read_until(child.out, out, std::chrono::steady_clock::time_point::max());
  ::close(child.out);
  int status = 0;
  ::waitpid(child.pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << out;
  EXPECT_EQ(WEXITSTATUS(status), 0) << out;
  // Cut inside a line (short write), or, when a line ended exactly at the
  // limit, refused whole (EFBIG).
  EXPECT_TRUE(out.find("failed short write: ") != std::string::npos ||
              out.find("failed write failed: " + std::string(std::strerror(EFBIG))) != std::string::npos)
      << out;
  EXPECT_LE(fs::file_size(tmp.events()), 40000u);
  const FileCheck check = check_file(tmp.events());
  EXPECT_EQ(check.error, "");
  Recorder rec;
  ASSERT_TRUE(rec.open(tmp.session(), demo_info()));
  EXPECT_EQ(rec.resume_report().bytes_dropped, 0u);
}

// 50 runs of the driver on one session folder, each SIGKILLed after a random
// 5-300 ms (seeded). Every other run also simulates a power cut: the file is
// truncated at a random byte after the last synced size (what an fsync
// guarantees; SIGKILL alone leaves the page cache, so it never cuts a line).
// After each run the session is reopened (repair) and closed, and the whole
// file must be valid with every trial the driver reported synced.
TEST(SessionCrash, SigkillAtRandomPointsNeverLosesASyncedTrial) {
  TempDir tmp;
  std::mt19937 rng(20240501);
  std::uniform_int_distribution<int> delay_ms(5, 300);
  std::set<int> synced;
  int runs = 0, opened_runs = 0, power_cuts = 0, repaired_runs = 0, closed_trials = 0, min_delay = 1000, max_delay = 0;
  std::uint64_t bytes_dropped = 0;
  std::uintmax_t durable_size = 0;  // after the last reopen + close (fsync'ed)
  std::size_t lines = 0, trials_in_file = 0;
  for (int run = 0; run < 50; ++run) {
    SCOPED_TRACE("run " + std::to_string(run));
    const int delay = delay_ms(rng);
    min_delay = std::min(min_delay, delay);
    max_delay = std::max(max_delay, delay);
    Child child = spawn_driver({tmp.session(), std::to_string(1000 + run)});
    std::string out;
    const bool ended = read_until(child.out, out, std::chrono::steady_clock::now() + std::chrono::milliseconds(delay));
    ::kill(child.pid, SIGKILL);
    int status = 0;
    ::waitpid(child.pid, &status, 0);
    read_until(child.out, out, std::chrono::steady_clock::time_point::max());
    ::close(child.out);
    ASSERT_FALSE(ended && !WIFSIGNALED(status)) << "the driver stopped by itself: " << out;
    ++runs;
    std::istringstream lines_out(out);
    std::uintmax_t synced_size = durable_size;
    for (std::string line; std::getline(lines_out, line);) {
      ASSERT_NE(line.rfind("error ", 0), 0u) << line;
      if (line.rfind("opened ", 0) == 0) ++opened_runs;
      if (line.rfind("synced ", 0) != 0) continue;
      std::istringstream fields(line.substr(7));
      int trial = 0;
      long long size = -1;
      fields >> trial >> size;
      ASSERT_GT(trial, 0) << line;
      ASSERT_GE(size, 0) << line;
      synced.insert(trial);
      synced_size = std::max<std::uintmax_t>(synced_size, static_cast<std::uintmax_t>(size));
    }
    if (!fs::exists(tmp.events())) continue;  // killed before it made the file
    const std::uintmax_t size = fs::file_size(tmp.events());
    if (run % 2 == 1 && size > synced_size) {
      const auto cut = std::uniform_int_distribution<std::uintmax_t>(synced_size, size - 1)(rng);
      fs::resize_file(tmp.events(), cut);
      ++power_cuts;
    }
    // Reopen (repairing a cut line, closing a trial left open), then check.
    {
      Recorder rec;
      ASSERT_TRUE(rec.open(tmp.session(), demo_info())) << rec.status().error;
      const auto report = rec.resume_report();
      if (report.bytes_dropped > 0) ++repaired_runs;
      if (report.closed_trial > 0) ++closed_trials;
      bytes_dropped += report.bytes_dropped;
      rec.close();
      EXPECT_FALSE(rec.status().failed) << rec.status().error;
    }
    durable_size = fs::file_size(tmp.events());
    const FileCheck check = check_file(tmp.events());
    ASSERT_EQ(check.error, "");
    for (int trial : synced) ASSERT_EQ(check.ended_trials.count(trial), 1u) << "synced trial " << trial << " lost";
    lines = check.lines;
    trials_in_file = check.ended_trials.size();
  }
  std::cout << "[ crash    ] " << runs << " runs killed after " << min_delay << "-" << max_delay << " ms; "
            << opened_runs << " had opened the session; " << power_cuts << " power cuts simulated; " << synced.size()
            << " trials reported synced, all kept; " << trials_in_file << " trials and " << lines
            << " lines in the file; " << repaired_runs << " reopens repaired a cut line (" << bytes_dropped
            << " bytes dropped), " << closed_trials << " closed a trial left open\n";
  RecordProperty("synced_trials", static_cast<int>(synced.size()));
  RecordProperty("repaired_runs", repaired_runs);
  EXPECT_GT(synced.size(), 50u);
  EXPECT_GT(repaired_runs, 0);
}

}  // namespace
