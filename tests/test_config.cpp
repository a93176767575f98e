// The application config: defaults, the shipped examples, and every kind of bad input
// naming its key and the allowed range. Kalibr camchain.yaml against the EuRoC files.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "firmware_like/app/config.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {

using swba::test::ReadFile;

struct Parsed {
  Status status;  // its key may point into the tree: the tree lives as long as this
  AppConfig config;
  std::string error;
  std::unique_ptr<ConfigTree> tree;
};

Parsed ParseText(const std::string& yaml) {
  Parsed p;
  p.tree = std::make_unique<ConfigTree>();
  ConfigError err;
  p.status = p.tree->LoadFromString(yaml.c_str());
  if (p.status.ok()) p.status = ParseConfig(*p.tree, &p.config, &err);
  p.error = err.text;
  return p;
}

std::string ConfigPath(const char* name) {
  // The tests run from the build tree; the examples live in <source>/config.
  return std::string(SWBA_SOURCE_DIR) + "/config/" + name;
}

}  // namespace

TEST_CASE("an empty config gives the documented defaults") {
  const Parsed p = ParseText("%YAML:1.0\nboard: sim\n");
  REQUIRE_OK(p.status);
  CHECK(p.config.board == BoardKind::kSim);
  CHECK(p.config.window.mode == WindowMode::kMarginalize);
  CHECK(p.config.window.max_keyframes == kMaxKeyframes);
  CHECK(p.config.BudgetMs() == Approx(50.0));
  CHECK(std::string(p.config.output.directory) == "out");
}

TEST_CASE("the shipped config examples parse") {
  for (const char* name : {"sim.yaml", "euroc.yaml", "kitti.yaml", "board.yaml"}) {
    INFO(name);
    auto tree = std::make_unique<ConfigTree>();
    AppConfig c;
    ConfigError err;
    const Status s = LoadConfig(ConfigPath(name).c_str(), tree.get(), &c, &err);
    INFO(err.text);
    REQUIRE(s.ok());
  }
}

TEST_CASE("values are read into the config") {
  const Parsed p = ParseText(
      "%YAML:1.0\nboard: replay\ncamera:\n  fps: 10\nwindow:\n  mode: fixed\n  max_keyframes: 5\n  loss: cauchy\n"
      "loop:\n  budget_ms: 80\n  deterministic: true\nreplay:\n  dataset: kitti\n  root: /data/kitti\n"
      "sim:\n  faults:\n    drop_left: 0.25\n");
  REQUIRE_OK(p.status);
  CHECK(p.config.board == BoardKind::kReplay);
  CHECK(p.config.window.mode == WindowMode::kFixed);
  CHECK(p.config.window.max_keyframes == 5u);
  CHECK(p.config.window.loss.type == LossType::kCauchy);
  CHECK(p.config.BudgetMs() == Approx(80.0));
  CHECK(p.config.loop.deterministic);
  CHECK(p.config.replay.kitti);
  CHECK(std::string(p.config.replay.root) == "/data/kitti");
  CHECK(p.config.sim.drop_left == Approx(0.25));
}

TEST_CASE("a capacity above the compile-time maximum names the key and the range") {
  const Parsed p = ParseText("%YAML:1.0\nwindow:\n  max_keyframes: 12\n");
  REQUIRE_FALSE(p.status.ok());
  CHECK(p.status.code() == StatusCode::kOutOfRange);
  CHECK(std::string(p.status.key()) == "window.max_keyframes");
  INFO(p.error);
  CHECK(p.error.find("window.max_keyframes = 12") != std::string::npos);
  CHECK(p.error.find("[3, 10]") != std::string::npos);
}

TEST_CASE("bad values are refused with the key and what is allowed") {
  struct Case {
    const char* yaml;
    const char* key;
    const char* allowed;
  };
  const Case cases[] = {
      {"window:\n  mode: sideways\n", "window.mode", "fixed, marginalize"},
      {"window:\n  max_landmarks: 100.5\n", "window.max_landmarks", "an integer"},
      {"window:\n  sigma_px: -1\n", "window.sigma_px", "a number in"},
      {"board: rocket\n", "board", "sim, replay, linux"},
      {"loop:\n  deterministic: maybe\n", "loop.deterministic", "true, false"},
      {"camera:\n  fps: [1, 2]\n", "camera.fps", "one number"},
      {"sim:\n  faults:\n    drop_left: 1.5\n", "sim.faults.drop_left", "[0, 1]"},
      {"output:\n  directory: 3\n", "output.directory", "a path"},
      {"windw:\n  mode: fixed\n", "windw.mode", "unknown key"},
      {"window:\n  min_depth_m: 50\n  max_depth_m: 10\n", "window.min_depth_m", "below window.max_depth_m"},
      {"board: replay\n", "replay.root", "needs replay.root"},
      {"calibration:\n  source: inline\n  left:\n    intrinsics: [1, 2, 3]\n", "calibration.left.intrinsics", "4 numbers"},
  };
  for (const Case& c : cases) {
    const Parsed p = ParseText(std::string("%YAML:1.0\n") + c.yaml);
    INFO(c.yaml << " -> " << p.error);
    REQUIRE_FALSE(p.status.ok());
    REQUIRE(p.status.key() != nullptr);
    CHECK(std::string(p.status.key()) == c.key);
    CHECK(p.error.find(c.allowed) != std::string::npos);
  }
}

TEST_CASE("the front-end's work caps are read, and out-of-range ones refused with the key and range") {
  const Parsed ok = ParseText(
      "%YAML:1.0\nfrontend:\n  max_tracks: 200\n  max_lk_iterations: 20000\n  max_detect_cells: 100\n"
      "  max_zncc_evaluations: 30000\n  max_ransac_iterations: 96\n");
  REQUIRE_OK(ok.status);
  CHECK(ok.config.frontend.max_tracks == 200);
  CHECK(ok.config.frontend.max_lk_iterations == 20000);
  CHECK(ok.config.frontend.max_detect_cells == 100);
  CHECK(ok.config.frontend.max_zncc_evaluations == 30000);
  CHECK(ok.config.frontend.max_ransac_iterations == 96);
  struct Case {
    const char* yaml;
    const char* key;
    const char* range;
  };
  const Case cases[] = {
      {"max_tracks: 301", "frontend.max_tracks", "[1, 300]"},
      {"max_lk_iterations: 87", "frontend.max_lk_iterations", "[88, 1000000]"},
      {"max_detect_cells: 0", "frontend.max_detect_cells", "[1, 4096]"},
      {"max_zncc_evaluations: 100", "frontend.max_zncc_evaluations", "[1024, 1000000]"},
      {"max_ransac_iterations: 200", "frontend.max_ransac_iterations", "[16, 192]"},
  };
  for (const Case& c : cases) {
    const Parsed p = ParseText(std::string("%YAML:1.0\nfrontend:\n  ") + c.yaml + "\n");
    INFO(c.yaml << " -> " << p.error);
    REQUIRE_FALSE(p.status.ok());
    CHECK(p.status.code() == StatusCode::kOutOfRange);
    REQUIRE(p.status.key() != nullptr);
    CHECK(std::string(p.status.key()) == c.key);
    CHECK(p.error.find(c.range) != std::string::npos);
  }
}

TEST_CASE("the map tracking keys are read, and out-of-range ones refused with the key and range") {
  const Parsed ok = ParseText(
      "%YAML:1.0\nfrontend:\n  map_capacity: 64\n  map_search_radius_px: 12\n  max_map_searches: 32\n");
  REQUIRE_OK(ok.status);
  CHECK(ok.config.frontend.map_capacity == 64);
  CHECK(ok.config.frontend.map_search_radius_px == 12);
  CHECK(ok.config.frontend.max_map_searches == 32);
  const char* const cases[][3] = {
      {"map_capacity: 4097", "frontend.map_capacity", "[0, 4096]"},
      {"map_search_radius_px: 1", "frontend.map_search_radius_px", "[2, 128]"},
      {"max_map_searches: 0", "frontend.max_map_searches", "[1, 4096]"},
  };
  for (const auto& c : cases) {
    const Parsed p = ParseText(std::string("%YAML:1.0\nfrontend:\n  ") + c[0] + "\n");
    INFO(c[0] << " -> " << p.error);
    REQUIRE_FALSE(p.status.ok());
    CHECK(p.status.code() == StatusCode::kOutOfRange);
    REQUIRE(p.status.key() != nullptr);
    CHECK(std::string(p.status.key()) == c[1]);
    CHECK(p.error.find(c[2]) != std::string::npos);
  }
}

TEST_CASE("a failed parse leaves the config untouched") {
  auto tree = std::make_unique<ConfigTree>();
  REQUIRE_OK(tree->LoadFromString("%YAML:1.0\nwindow:\n  mode: fixed\n  max_keyframes: 99\n"));
  AppConfig c;
  c.window.max_keyframes = 7;
  ConfigError err;
  REQUIRE_FALSE(ParseConfig(*tree, &c, &err).ok());
  CHECK(c.window.max_keyframes == 7u);
  CHECK(c.window.mode == WindowMode::kMarginalize);
}

TEST_CASE("broken files: missing, truncated, not YAML") {
  auto tree = std::make_unique<ConfigTree>();
  AppConfig c;
  ConfigError err;
  CHECK(LoadConfig("/nonexistent/swba.yaml", tree.get(), &c, &err).code() == StatusCode::kNotFound);
  const std::string path = "test_config_truncated.yaml";
  {
    std::ofstream f(path);
    f << "%YAML:1.0\nwindow:\n  mode: [fixed, \n";
  }
  const Status s = LoadConfig(path.c_str(), tree.get(), &c, &err);
  CHECK(s.code() == StatusCode::kParseError);
  CHECK(std::string(err.text).find(path) != std::string::npos);
  CHECK(tree->LoadFromString("").code() != StatusCode::kOk);
}

TEST_CASE("inline calibration in swba's own format") {
  const Parsed p = ParseText(
      "%YAML:1.0\ncalibration:\n  source: inline\n  left:\n    intrinsics: [458, 457, 367, 248]\n"
      "    distortion: [-0.28, 0.07, 0.0002, 0.00002]\n  right:\n    intrinsics: [457, 456, 380, 255]\n"
      "  T_right_left: [1, 0, 0, -0.11, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n");
  REQUIRE_OK(p.status);
  AppConfig c = p.config;
  auto scratch = std::make_unique<ConfigTree>();
  ConfigError err;
  REQUIRE_OK(ResolveCalibration(&c, scratch.get(), &err));
  const StereoCalibration& s = c.calibration.inline_calibration;
  CHECK(s.left.fx == 458.0);
  CHECK(s.left.k1 == Approx(-0.28));
  CHECK(s.Baseline() == Approx(0.11));
  CHECK(s.left.width == 752);

  const Parsed bad = ParseText(
      "%YAML:1.0\ncalibration:\n  source: inline\n  left:\n    intrinsics: [458, 457, 367, 248]\n"
      "  right:\n    intrinsics: [457, 456, 380, 255]\n"
      "  T_right_left: [1, 0, 0, -0.11, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n");
  REQUIRE_FALSE(bad.status.ok());
  CHECK(std::string(bad.status.key()) == "calibration.T_right_left");
}

TEST_CASE("a Kalibr camchain.yaml loads to the same calibration as the EuRoC sensor.yaml pair") {
  const std::string root = swba::test::DataDir() + "/euroc_v101_micro/mav0";
  SWBA_REQUIRE_DATA(root + "/cam0/sensor.yaml");
  auto scratch = std::make_unique<ConfigTree>();
  StereoCalibration k, e;
  ConfigError err;
  const Status s = LoadKalibrCamchain(ConfigPath("camchain-example.yaml").c_str(), scratch.get(), &k, &err);
  INFO(err.text);
  REQUIRE_OK(s);
  REQUIRE_OK(LoadEurocStereoCalibration((root + "/cam0/sensor.yaml").c_str(), (root + "/cam1/sensor.yaml").c_str(), &e));
  CHECK(k.left.fx == e.left.fx);
  CHECK(k.right.cx == e.right.cx);
  CHECK(k.right.k1 == e.right.k1);
  CHECK((k.T_right_left.Matrix() - e.T_right_left.Matrix()).norm() < 1e-9);
  CHECK((k.T_body_left.Matrix() - e.T_body_left.Matrix()).norm() < 1e-9);
  CHECK(k.Baseline() == Approx(0.110).epsilon(0.01));
}

TEST_CASE("broken Kalibr files name the key") {
  auto scratch = std::make_unique<ConfigTree>();
  const std::string good = ReadFile(ConfigPath("camchain-example.yaml"));
  struct Case {
    const char* from;
    const char* to;
    const char* key;
  };
  const Case cases[] = {
      {"camera_model: pinhole", "camera_model: omni", "cam0.camera_model"},
      {"T_cn_cnm1:", "T_cn_cnm1_typo:", "cam1.T_cn_cnm1"},
      {"  - [0, 0, 0, 1]\n  cam_overlaps: [0]", "  - [0, 0, 0, 2]\n  cam_overlaps: [0]", "cam1.T_cn_cnm1"},
      {"intrinsics: [458.654, 457.296, 367.215, 248.375]", "intrinsics: [458.654, 457.296]", "cam0.intrinsics"},
  };
  for (const Case& c : cases) {
    std::string text = good;
    const std::size_t at = text.find(c.from);
    REQUIRE(at != std::string::npos);
    text.replace(at, std::strlen(c.from), c.to);
    const std::string path = "test_config_camchain.yaml";
    {
      std::ofstream f(path);
      f << text;
    }
    StereoCalibration k;
    ConfigError err;
    const Status s = LoadKalibrCamchain(path.c_str(), scratch.get(), &k, &err);
    INFO(c.to << " -> " << err.text);
    REQUIRE_FALSE(s.ok());
    REQUIRE(s.key() != nullptr);
    CHECK(std::string(s.key()) == c.key);
  }
}

namespace {

// One row of the rejected-config table in docs/reliability.md:
// | `a.b: v; a.c: w` | `key` | `message` |
struct DocRow {
  std::string lines, key, message;
};

std::string StripTicks(std::string s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '`')) s.erase(s.begin());
  while (!s.empty() && (s.back() == ' ' || s.back() == '`')) s.pop_back();
  return s;
}

std::vector<DocRow> ReadRejectedConfigTable() {
  const std::string doc = ReadFile(std::string(SWBA_SOURCE_DIR) + "/docs/reliability.md");
  const std::string begin = "<!-- rejected-configs:begin -->", end = "<!-- rejected-configs:end -->";
  const std::size_t b = doc.find(begin), e = doc.find(end);
  std::vector<DocRow> rows;
  if (b == std::string::npos || e == std::string::npos || e < b) return rows;
  std::size_t at = b + begin.size();
  while (at < e) {
    const std::size_t nl = std::min(doc.find('\n', at), e);
    const std::string line = doc.substr(at, nl - at);
    at = nl + 1;
    if (line.size() < 2 || line[0] != '|' || line.find("---") != std::string::npos) continue;
    // Cells are separated by " | " (messages contain no pipes).
    std::vector<std::string> cells;
    std::size_t from = 1;
    for (;;) {
      const std::size_t bar = line.find(" | ", from);
      if (bar == std::string::npos) {
        std::string last = line.substr(from);
        if (!last.empty() && last.back() == '|') last.pop_back();
        cells.push_back(StripTicks(last));
        break;
      }
      cells.push_back(StripTicks(line.substr(from, bar - from)));
      from = bar + 3;
    }
    if (cells.size() != 3 || cells[0] == "config lines") continue;
    rows.push_back({cells[0], cells[1], cells[2]});
  }
  return rows;
}

// "window.loss: cauchy; window.loss_scale: 0" -> nested YAML, sections opened once.
std::string DottedToYaml(const std::string& lines) {
  std::string yaml = "%YAML:1.0\n";
  std::vector<std::string> open;
  std::size_t at = 0;
  while (at <= lines.size()) {
    std::size_t semi = lines.find("; ", at);
    if (semi == std::string::npos) semi = lines.size();
    const std::string item = lines.substr(at, semi - at);
    at = semi + 2;
    const std::size_t colon = item.find(": ");
    if (colon == std::string::npos) continue;
    std::vector<std::string> path;
    std::size_t p = 0;
    const std::string dotted = item.substr(0, colon);
    while (p <= dotted.size()) {
      std::size_t dot = dotted.find('.', p);
      if (dot == std::string::npos) dot = dotted.size();
      path.push_back(dotted.substr(p, dot - p));
      p = dot + 1;
    }
    std::size_t common = 0;
    while (common + 1 < path.size() && common < open.size() && open[common] == path[common]) ++common;
    open.resize(common);
    for (std::size_t i = common; i + 1 < path.size(); ++i) {
      yaml += std::string(2 * i, ' ') + path[i] + ":\n";
      open.push_back(path[i]);
    }
    yaml += std::string(2 * (path.size() - 1), ' ') + path.back() + ": " + item.substr(colon + 2) + "\n";
  }
  return yaml;
}

}  // namespace

TEST_CASE("every rejected config listed in docs/reliability.md gives exactly the listed key and message") {
  const std::vector<DocRow> rows = ReadRejectedConfigTable();
  REQUIRE(rows.size() >= 30);
  for (const DocRow& row : rows) {
    const std::string yaml = DottedToYaml(row.lines);
    Parsed p = ParseText(yaml);
    // App::Init resolves the calibration next (files named by the config are read there).
    std::unique_ptr<ConfigTree> scratch = std::make_unique<ConfigTree>();
    if (p.status.ok()) {
      ConfigError err;
      p.status = ResolveCalibration(&p.config, scratch.get(), &err);
      p.error = err.text;
    }
    // The source name comes first in every message (swba_fw: the config file's path); the
    // table lists what follows it.
    const std::string source = "(string): ";
    const std::string message = p.error.compare(0, source.size(), source) == 0 ? p.error.substr(source.size()) : p.error;
    INFO(row.lines << "\n" << yaml << "-> key " << (p.status.key() ? p.status.key() : "(none)") << ", message:\n| `"
                   << row.lines << "` | `" << (p.status.key() ? p.status.key() : "") << "` | `" << message << "` |");
    CHECK_FALSE(p.status.ok());
    CHECK(p.status.key() != nullptr);
    CHECK(std::string(p.status.key() ? p.status.key() : "") == row.key);
    CHECK(message == row.message);
  }
}

TEST_CASE("loop_closure keys are read, one out of range is named with its range") {
  const Parsed p = ParseText(
      "%YAML:1.0\nloop_closure:\n  enabled: true\n  queue_capacity: 8\n  max_keyframes: 512\n  min_loops: 3\n"
      "  deadline_ms: 500\n  apply_delay_frames: 20\n  wait_ms: 100\n  cpu: 0\n  nice: 5\n");
  REQUIRE_OK(p.status);
  const LoopClosureConfig& lc = p.config.loop_closure;
  CHECK(lc.enabled);
  CHECK(lc.queue_capacity == 8u);
  CHECK(lc.max_keyframes == 512u);
  CHECK(lc.min_loops == 3u);
  CHECK(lc.deadline_ms == 500.0);
  CHECK(lc.apply_delay_frames == 20u);
  CHECK(lc.wait_ms == 100.0);
  CHECK(lc.cpu == 0);
  CHECK(lc.nice == 5);
  CHECK_FALSE(AppConfig{}.loop_closure.enabled);  // off unless asked
  const Parsed bad = ParseText("%YAML:1.0\nloop_closure:\n  queue_capacity: 1\n");
  CHECK(bad.status.code() == StatusCode::kOutOfRange);
  REQUIRE(bad.status.key() != nullptr);
  CHECK(std::string(bad.status.key()) == "loop_closure.queue_capacity");
  CHECK(bad.error.find("[2, 1024]") != std::string::npos);
  const Parsed huge = ParseText("%YAML:1.0\nloop_closure:\n  max_keyframes: 5000\n");
  CHECK(huge.status.code() == StatusCode::kOutOfRange);
}
