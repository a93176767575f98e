// The run report line (JSON), JsonFields, latency percentiles and TUM lines.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>
#include <unistd.h>

#include "firmware_like/report/run_report.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::report;

namespace {

// A strict little JSON parser (RFC 8259 subset sufficient for our output): returns
// false on any syntax error. Collects the top-level object's keys in order.
struct JsonParser {
  const char* p;
  std::vector<std::string> top_keys;
  int depth = 0;
  void Ws() {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
  }
  bool String(std::string* out) {
    if (*p != '"') return false;
    ++p;
    while (*p != '"') {
      if (*p == '\0' || static_cast<unsigned char>(*p) < 0x20) return false;
      if (*p == '\\') {
        ++p;
        if (std::strchr("\"\\/bfnrt", *p) != nullptr && *p != '\0') {
          if (out) out->push_back(*p);
          ++p;
        } else if (*p == 'u') {
          for (int i = 1; i <= 4; ++i) {
            if (!std::isxdigit(static_cast<unsigned char>(p[i]))) return false;
          }
          p += 5;
        } else {
          return false;
        }
      } else {
        if (out) out->push_back(*p);
        ++p;
      }
    }
    ++p;
    return true;
  }
  bool Number() {
    const char* s = p;
    if (*p == '-') ++p;
    if (!std::isdigit(static_cast<unsigned char>(*p))) return false;
    if (*p == '0') ++p;
    else while (std::isdigit(static_cast<unsigned char>(*p))) ++p;
    if (*p == '.') {
      ++p;
      if (!std::isdigit(static_cast<unsigned char>(*p))) return false;
      while (std::isdigit(static_cast<unsigned char>(*p))) ++p;
    }
    if (*p == 'e' || *p == 'E') {
      ++p;
      if (*p == '+' || *p == '-') ++p;
      if (!std::isdigit(static_cast<unsigned char>(*p))) return false;
      while (std::isdigit(static_cast<unsigned char>(*p))) ++p;
    }
    return p > s;
  }
  bool Value() {
    Ws();
    if (*p == '{') return Object();
    if (*p == '[') {
      ++p;
      Ws();
      if (*p == ']') {
        ++p;
        return true;
      }
      for (;;) {
        if (!Value()) return false;
        Ws();
        if (*p == ',') {
          ++p;
          continue;
        }
        if (*p == ']') {
          ++p;
          return true;
        }
        return false;
      }
    }
    if (*p == '"') return String(nullptr);
    for (const char* lit : {"null", "true", "false"}) {
      if (std::strncmp(p, lit, std::strlen(lit)) == 0) {
        p += std::strlen(lit);
        return true;
      }
    }
    return Number();
  }
  bool Object() {
    ++p;
    ++depth;
    Ws();
    if (*p == '}') {
      ++p;
      --depth;
      return true;
    }
    for (;;) {
      Ws();
      std::string key;
      if (!String(&key)) return false;
      if (depth == 1) top_keys.push_back(key);
      Ws();
      if (*p != ':') return false;
      ++p;
      if (!Value()) return false;
      Ws();
      if (*p == ',') {
        ++p;
        continue;
      }
      if (*p == '}') {
        ++p;
        --depth;
        return true;
      }
      return false;
    }
  }
};

bool ParseJsonObject(const std::string& s, std::vector<std::string>* keys = nullptr) {
  JsonParser j{s.c_str(), {}};
  j.Ws();
  if (*j.p != '{') return false;
  if (!j.Object()) return false;
  j.Ws();
  if (*j.p != '\0') return false;
  if (keys) *keys = j.top_keys;
  return true;
}

const std::vector<std::string> kReportKeys = {
    "frames",       "keyframes",    "path_length_m", "ate_rmse_m",      "rpe_trans_pct",     "drift_pct",
    "t_err_pct",    "r_err_deg_per_100m",             "frame_ms_p50",    "frame_ms_p99",      "frame_ms_max",
    "deadline_misses", "allocs_after_init", "mode"};

std::string Format(const RunReport& r, const char* extra = nullptr) {
  char buf[2048];
  REQUIRE_OK(FormatRunReportJson(r, extra, buf, sizeof(buf)));
  return buf;
}

// The value printed for `key` in a flat JSON line.
std::string ValueOf(const std::string& line, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  const std::size_t at = line.find(k);
  REQUIRE(at != std::string::npos);
  const std::size_t start = at + k.size();
  const std::size_t end = line.find_first_of(",}", start);
  return line.substr(start, end - start);
}

}  // namespace

TEST_CASE("run report: a default report prints every field, unmeasured ones as null") {
  RunReport r;
  const std::string line = Format(r);
  CHECK(line ==
        "{\"frames\": 0, \"keyframes\": 0, \"path_length_m\": null, \"ate_rmse_m\": null, "
        "\"rpe_trans_pct\": null, \"drift_pct\": null, \"t_err_pct\": null, "
        "\"r_err_deg_per_100m\": null, \"frame_ms_p50\": null, "
        "\"frame_ms_p99\": null, \"frame_ms_max\": null, \"deadline_misses\": 0, "
        "\"allocs_after_init\": 0, \"mode\": \"\"}");
  std::vector<std::string> keys;
  REQUIRE(ParseJsonObject(line, &keys));
  CHECK(keys == kReportKeys);
}

TEST_CASE("run report: numbers round-trip exactly, infinities are null, strings are escaped") {
  RunReport r;
  r.frames = 18446744073709551615ull;
  r.keyframes = 123;
  r.path_length_m = 58.123456789012345;
  r.ate_rmse_m = 0.1 + 0.2;  // 0.30000000000000004
  r.rpe_trans_pct = 1e-7;
  r.drift_pct = HUGE_VAL;
  r.frame_ms_p50 = 12.5;
  r.frame_ms_p99 = -HUGE_VAL;
  r.frame_ms_max = 3e200;
  r.deadline_misses = 7;
  r.allocs_after_init = 0;
  r.mode = "marg\"inal\\ize\n";
  const std::string line = Format(r);
  INFO(line);
  std::vector<std::string> keys;
  REQUIRE(ParseJsonObject(line, &keys));
  CHECK(keys == kReportKeys);
  CHECK(line.find('\n') == std::string::npos);
  CHECK(ValueOf(line, "frames") == "18446744073709551615");
  CHECK(std::strtod(ValueOf(line, "path_length_m").c_str(), nullptr) == r.path_length_m);
  CHECK(std::strtod(ValueOf(line, "ate_rmse_m").c_str(), nullptr) == r.ate_rmse_m);
  CHECK(std::strtod(ValueOf(line, "rpe_trans_pct").c_str(), nullptr) == r.rpe_trans_pct);
  CHECK(std::strtod(ValueOf(line, "frame_ms_max").c_str(), nullptr) == r.frame_ms_max);
  CHECK(ValueOf(line, "frame_ms_p50") == "12.5");
  CHECK(ValueOf(line, "drift_pct") == "null");
  CHECK(ValueOf(line, "frame_ms_p99") == "null");
  CHECK(line.find("\"mode\": \"marg\\\"inal\\\\ize\\n\"}") != std::string::npos);
}

TEST_CASE("run report: extra fields, nested objects built with JsonFields") {
  char extra[512];
  JsonFields x(extra, sizeof(extra));
  x.Unsigned("dropped_frames", 3)
      .BeginObject("stages")
      .BeginObject("frontend")
      .Number("p50", 4.25)
      .Number("p99", std::nan(""))
      .EndObject()
      .BeginObject("solver")
      .Number("p50", 9.0)
      .EndObject()
      .EndObject()
      .Integer("offset_ns", -42)
      .Bool("faults", true)
      .String("board", "sim \"rig\"");
  REQUIRE(x.ok());
  const std::string line = Format(RunReport{}, extra);
  INFO(line);
  std::vector<std::string> keys;
  REQUIRE(ParseJsonObject(line, &keys));
  std::vector<std::string> expected = kReportKeys;
  for (const char* k : {"dropped_frames", "stages", "offset_ns", "faults", "board"}) expected.push_back(k);
  CHECK(keys == expected);
  CHECK(line.find("\"stages\": {\"frontend\": {\"p50\": 4.25, \"p99\": null}, \"solver\": {\"p50\": 9}}") !=
        std::string::npos);
  // Per-stage latency objects.
  LatencyStats fe;
  fe.count = 3;
  fe.p50 = 1.5;
  fe.p99 = fe.p999 = fe.max = 2.0;
  fe.mean = 1.25;
  char stages[256];
  JsonFields st(stages, sizeof(stages));
  st.BeginObject("stages").Latency("frontend", fe).Latency("solver", LatencyStats{}).EndObject();
  REQUIRE(st.ok());
  CHECK(std::string(stages) ==
        "\"stages\": {\"frontend\": {\"count\": 3, \"p50\": 1.5, \"p99\": 2, \"p999\": 2, \"max\": 2, "
        "\"mean\": 1.25}, \"solver\": {\"count\": 0, \"p50\": null, \"p99\": null, \"p999\": null, "
        "\"max\": null, \"mean\": null}}");
  REQUIRE(ParseJsonObject(Format(RunReport{}, stages)));

  // Leading separators in a hand-written extra string are tolerated; empty means none.
  REQUIRE(ParseJsonObject(Format(RunReport{}, " , \"a\": 1 ")));
  CHECK(Format(RunReport{}, "") == Format(RunReport{}, nullptr));
  CHECK(Format(RunReport{}, " ,") == Format(RunReport{}));
  const std::string multi = Format(RunReport{}, "\"a\": 1,\n\"b\": {\r\n\"c\": 2}\n");
  CHECK(multi.find('\n') == std::string::npos);
  CHECK(multi.find('\r') == std::string::npos);
  REQUIRE(ParseJsonObject(multi));

  // A too-small buffer and unbalanced objects are reported by ok().
  char tiny[16];
  JsonFields t(tiny, sizeof(tiny));
  t.Number("a_rather_long_key", 1.0);
  CHECK_FALSE(t.ok());
  CHECK(std::strlen(tiny) < sizeof(tiny));
  char buf[64];
  JsonFields u(buf, sizeof(buf));
  u.BeginObject("open");
  CHECK_FALSE(u.ok());
  JsonFields v(buf, sizeof(buf));
  v.EndObject();
  CHECK_FALSE(v.ok());
}

TEST_CASE("run report: a small buffer is truncated, NUL-terminated and reported") {
  char buf[40];
  std::size_t needed = 0;
  const Status st = FormatRunReportJson(RunReport{}, nullptr, buf, sizeof(buf), &needed);
  CHECK(st.code() == StatusCode::kCapacityExceeded);
  CHECK(std::strlen(buf) == sizeof(buf) - 1);
  CHECK(needed == Format(RunReport{}).size());
  char exact[512];
  REQUIRE(needed < sizeof(exact));
  REQUIRE_OK(FormatRunReportJson(RunReport{}, nullptr, exact, needed + 1, &needed));
  CHECK(FormatRunReportJson(RunReport{}, nullptr, exact, needed, nullptr).code() ==
        StatusCode::kCapacityExceeded);
  CHECK(FormatRunReportJson(RunReport{}, nullptr, nullptr, 10).code() == StatusCode::kInvalidArgument);
}

TEST_CASE("run report: written to a FILE* as one line") {
  RunReport r;
  r.frames = 1200;
  r.mode = "fixed";
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  REQUIRE_OK(WriteRunReportJson(f, r, "\"x\": 1"));
  std::rewind(f);
  char buf[1024] = {};
  const std::size_t n = std::fread(buf, 1, sizeof(buf) - 1, f);
  std::fclose(f);
  const std::string s(buf, n);
  REQUIRE(!s.empty());
  CHECK(s.back() == '\n');
  CHECK(std::count(s.begin(), s.end(), '\n') == 1);
  CHECK(s.substr(0, s.size() - 1) == Format(r, "\"x\": 1"));
  CHECK(WriteRunReportJson(nullptr, r, nullptr).code() == StatusCode::kInvalidArgument);
}

TEST_CASE("latency: nearest-rank percentiles") {
  std::vector<double> v(1000), scratch(1000);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<double>(1000 - i);  // 1000..1
  LatencyStats s;
  REQUIRE_OK(ComputeLatencyStats(v.data(), v.size(), scratch.data(), scratch.size(), &s));
  CHECK(s.count == 1000);
  CHECK(s.p50 == 500.0);
  CHECK(s.p99 == 990.0);
  CHECK(s.p999 == 999.0);
  CHECK(s.max == 1000.0);
  CHECK(s.mean == Approx(500.5));
  CHECK(v[0] == 1000.0);  // samples untouched

  // Against a full sort, for many sizes, with NaN/inf samples ignored.
  for (std::size_t n : {1u, 2u, 3u, 10u, 99u, 100u, 101u, 999u, 1001u, 4321u}) {
    std::vector<double> x(n + 2), sc(n + 2);
    for (std::size_t i = 0; i < n; ++i) x[i] = test::Uniform(0.0, 50.0);
    x[n] = std::nan("");
    x[n + 1] = HUGE_VAL;
    std::rotate(x.begin(), x.begin() + static_cast<long>(n / 2), x.end());
    std::vector<double> sorted(x.begin(), x.end());
    sorted.erase(std::remove_if(sorted.begin(), sorted.end(), [](double a) { return !std::isfinite(a); }),
                 sorted.end());
    std::sort(sorted.begin(), sorted.end());
    auto ref = [&](double p) {
      // Integer arithmetic for the rank: p is given in tenths of a percent.
      const auto p10 = static_cast<std::size_t>(std::llround(p * 10.0));
      const std::size_t k = (p10 * n + 999) / 1000;
      return sorted[std::max<std::size_t>(k, 1) - 1];
    };
    REQUIRE_OK(ComputeLatencyStats(x.data(), x.size(), sc.data(), sc.size(), &s));
    INFO("n = " << n);
    CHECK(s.count == n);
    CHECK(s.non_finite == 2);
    CHECK(s.p50 == ref(50.0));
    CHECK(s.p99 == ref(99.0));
    CHECK(s.p999 == ref(99.9));
    CHECK(s.max == sorted.back());
    std::vector<double> y = sorted;
    std::reverse(y.begin(), y.end());
    CHECK(PercentileInPlace(y.data(), y.size(), 90.0) == ref(90.0));
    CHECK(PercentileInPlace(y.data(), y.size(), 0.0) == sorted.front());
    CHECK(PercentileInPlace(y.data(), y.size(), 100.0) == sorted.back());
  }
  // No samples: defined zeros; a report built from it says null.
  REQUIRE_OK(ComputeLatencyStats(nullptr, 0, nullptr, 0, &s));
  CHECK(s.count == 0);
  CHECK(s.p99 == 0.0);
  RunReport r;
  SetLatencyFields(s, &r);
  CHECK(std::isnan(r.frame_ms_p50));
  CHECK(ComputeLatencyStats(v.data(), v.size(), scratch.data(), 10, &s).code() ==
        StatusCode::kInvalidArgument);
}

TEST_CASE("report fields from metrics: unmeasured figures become null") {
  TrajectoryMetrics m;
  RunReport r;
  SetTrajectoryFields(m, &r);
  CHECK(std::isnan(r.ate_rmse_m));
  CHECK(std::isnan(r.drift_pct));
  m.poses = 10;
  m.path_length_m = 5.0;
  m.ate.rmse_m = 0.1;
  m.rpe.pct_pairs = 0;
  m.drift.segments = 4;
  m.drift.trans_pct = 1.5;
  SetTrajectoryFields(m, &r);
  CHECK(r.path_length_m == 5.0);
  CHECK(r.ate_rmse_m == 0.1);
  CHECK(std::isnan(r.rpe_trans_pct));
  CHECK(r.drift_pct == 1.5);
  CHECK(std::isnan(r.t_err_pct));  // no 100 m segment
  CHECK(std::isnan(r.r_err_deg_per_100m));
  m.kitti.segments = 3;
  m.kitti.trans_pct = 2.5;
  m.kitti.rot_deg_per_m = 0.004;
  SetTrajectoryFields(m, &r);
  CHECK(r.t_err_pct == 2.5);
  CHECK(r.r_err_deg_per_100m == Approx(0.4));
}

TEST_CASE("TUM: one line with exact seconds and the pose") {
  const SE3 T(SO3::Exp(Vec3(0.1, -0.2, 0.3)), Vec3(1.5, -2.25, 1e5));
  char buf[kMaxTumLineLength];
  std::size_t len = 0;
  REQUIRE_OK(FormatTumLine(1403715273262142976LL, T, buf, sizeof(buf), &len));
  const std::string line(buf);
  INFO(line);
  CHECK(len == line.size());
  CHECK(line.rfind("1403715273.262142976 ", 0) == 0);
  CHECK(line.back() == '\n');
  double t, v[7];
  REQUIRE(std::sscanf(buf, "%lf %lf %lf %lf %lf %lf %lf %lf", &t, &v[0], &v[1], &v[2], &v[3], &v[4],
                      &v[5], &v[6]) == 8);
  CHECK(v[0] == Approx(1.5).margin(1e-9));
  CHECK(v[1] == Approx(-2.25).margin(1e-9));
  CHECK(v[2] == Approx(1e5).margin(1e-9));
  const Quat& q = T.rotation().quaternion();
  CHECK(v[3] == Approx(q.x()).margin(1e-9));
  CHECK(v[4] == Approx(q.y()).margin(1e-9));
  CHECK(v[5] == Approx(q.z()).margin(1e-9));
  CHECK(v[6] == Approx(q.w()).margin(1e-9));

  REQUIRE_OK(FormatTumLine(5, SE3(), buf, sizeof(buf)));
  CHECK(std::string(buf) == "0.000000005 0.000000000 0.000000000 0.000000000 0.000000000 0.000000000 0.000000000 1.000000000\n");
  REQUIRE_OK(FormatTumLine(-1500000000LL, SE3(), buf, sizeof(buf)));
  CHECK(std::string(buf).rfind("-1.500000000 ", 0) == 0);
  REQUIRE_OK(FormatTumLine(INT64_MIN, SE3(), buf, sizeof(buf)));
  CHECK(std::string(buf).rfind("-9223372036.854775808 ", 0) == 0);

  CHECK(FormatTumLine(0, SE3(SO3(), Vec3(std::nan(""), 0, 0)), buf, sizeof(buf)).code() ==
        StatusCode::kInvalidArgument);
  CHECK(buf[0] == '\0');
  CHECK(FormatTumLine(0, T, buf, 20).code() == StatusCode::kCapacityExceeded);
  CHECK(buf[0] == '\0');
}

TEST_CASE("TUM: a file with header, non-finite poses skipped") {
  char path[] = "/tmp/swba_test_tum_XXXXXX";
  const int fd = mkstemp(path);
  REQUIRE(fd >= 0);
  close(fd);
  std::vector<std::int64_t> t = {1000000000, 1050000000, 1100000000};
  std::vector<SE3> p = {SE3(), SE3(SO3(), Vec3(std::nan(""), 0, 0)), SE3(SO3(), Vec3(1, 2, 3))};
  std::size_t skipped = 0;
  REQUIRE_OK(WriteTumFile(path, t.data(), p.data(), p.size(), &skipped));
  CHECK(skipped == 1);
  std::FILE* f = std::fopen(path, "r");
  REQUIRE(f != nullptr);
  char line[kMaxTumLineLength];
  std::vector<std::string> lines;
  while (std::fgets(line, sizeof(line), f) != nullptr) lines.emplace_back(line);
  std::fclose(f);
  std::remove(path);
  REQUIRE(lines.size() == 3);
  CHECK(lines[0] == "# timestamp tx ty tz qx qy qz qw\n");
  CHECK(lines[1].rfind("1.000000000 ", 0) == 0);
  CHECK(lines[2].rfind("1.100000000 1.000000000 2.000000000 3.000000000 ", 0) == 0);
  CHECK(WriteTumFile("/nonexistent_dir_swba/t.txt", t.data(), p.data(), 3).code() == StatusCode::kIoError);
}

TEST_CASE("run report, TUM lines and percentiles do not allocate") {
  std::vector<double> lat(5000), scratch(5000);
  for (double& x : lat) x = test::Uniform(1.0, 40.0);
  const SE3 T(SO3::Exp(Vec3(0.1, -0.2, 0.3)), Vec3(1.5, -2.25, 3.0));
  char line[kMaxTumLineLength];
  char json[1024];
  char extra[256];
  LatencyStats s;
  Status st1, st2, st3;
  bool fields_ok = false;
  REQUIRE(alloc_guard::Installed());
  {
    alloc_guard::NoAllocScope scope;
    for (int i = 0; i < 100; ++i) {
      st1 = FormatTumLine(1403715273262142976LL + i * 50000000LL, T, line, sizeof(line));
    }
    st2 = ComputeLatencyStats(lat.data(), lat.size(), scratch.data(), scratch.size(), &s);
    RunReport r;
    SetLatencyFields(s, &r);
    r.mode = "marginalize";
    JsonFields x(extra, sizeof(extra));
    x.BeginObject("stages").Number("frontend_p50", 3.5).EndObject().Unsigned("dropped_frames", 2);
    fields_ok = x.ok();
    st3 = FormatRunReportJson(r, x.c_str(), json, sizeof(json));
    REQUIRE_NO_ALLOCATIONS(scope);
  }
  REQUIRE_OK(st1);
  REQUIRE_OK(st2);
  REQUIRE_OK(st3);
  CHECK(fields_ok);
  CHECK(ParseJsonObject(json));
}
