// The instruction-count projection (icount_model.hpp, docs/timing_budget.md).
#include "icount_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "timing_internal.hpp"

namespace swba::timing {

namespace {

// `key value...` lines, '#' starts a comment; calls `f(line number, key, rest)`.
template <typename F>
bool ReadKeyLines(const std::string& path, std::string* error, F&& f) {
  std::ifstream in(path);
  if (!in) {
    *error = "cannot open " + path;
    return false;
  }
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string key;
    if (!(ls >> key)) continue;
    std::string rest;
    std::getline(ls, rest);
    const std::size_t b = rest.find_first_not_of(" \t");
    rest = b == std::string::npos ? std::string() : rest.substr(b);
    if (rest.empty()) {
      *error = path + ":" + std::to_string(n) + ": key without value: " + key;
      return false;
    }
    if (!f(n, key, rest)) return false;
  }
  return true;
}

bool ParseNumbers(const std::string& s, std::vector<double>* out) {
  std::istringstream ls(s);
  std::string w;
  while (ls >> w) {
    char* end = nullptr;
    const double v = std::strtod(w.c_str(), &end);
    if (end == nullptr || *end != '\0' || !std::isfinite(v)) return false;
    out->push_back(v);
  }
  return true;
}

const StageResult* FindStage(const Report& r, const char* name) {
  for (const StageResult& s : r.stages) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

// The rate model's factor for a kind on a target (ProjectOnto's rule).
double RateFactor(const Report& r, const Target& t, const std::string& kind) {
  const double fl = t.flops_per_s > 0 ? t.flops_per_s : r.host_flops_per_s;
  const double px = t.pixel_ops_per_s > 0 ? t.pixel_ops_per_s : r.host_pixel_ops_per_s;
  const double mem = t.mem_bytes_per_s > 0 ? t.mem_bytes_per_s : r.host_mem_bytes_per_s;
  if (kind == "f64") return fl > 0 ? r.host_flops_per_s / fl : 0.0;
  if (kind == "mem") return mem > 0 ? r.host_mem_bytes_per_s / mem : 0.0;
  return px > 0 ? r.host_pixel_ops_per_s / px : 0.0;
}

}  // namespace

const KernelCount* IcountData::Find(const std::string& name) const {
  for (const KernelCount& k : kernels) {
    if (k.name == name) return &k;
  }
  return nullptr;
}

bool LoadIcountData(const std::string& path, IcountData* data, std::string* error) {
  IcountData d;
  d.source = path;
  const bool ok = ReadKeyLines(path, error, [&](int n, const std::string& key, const std::string& rest) {
    if (key == "commit") {
      d.commit = rest;
    } else if (key == "date") {
      d.date = rest;
    } else if (key == "host") {
      d.host = rest;
    } else if (key == "compiler") {
      d.compiler = rest;
    } else if (key == "qemu") {
      d.qemu = rest;
    } else if (key == "kernel") {
      // kernel NAME UNIT units1 insn1 units2 insn2
      std::istringstream ls(rest);
      KernelCount k;
      std::string nums;
      ls >> k.name >> k.unit;
      std::getline(ls, nums);
      std::vector<double> v;
      if (k.unit.empty() || !ParseNumbers(nums, &v) || v.size() != 4) {
        *error = path + ":" + std::to_string(n) + ": want: kernel NAME UNIT units1 insn1 units2 insn2";
        return false;
      }
      k.units1 = v[0];
      k.insn1 = v[1];
      k.units2 = v[2];
      k.insn2 = v[3];
      d.kernels.push_back(k);
    } else {
      *error = path + ":" + std::to_string(n) + ": unknown key " + key;
      return false;
    }
    return true;
  });
  if (!ok) return false;
  if (d.commit.empty() || d.kernels.empty()) {
    *error = path + ": no commit line or no kernel lines";
    return false;
  }
  *data = d;
  return true;
}

std::vector<std::string> CheckIcountData(const IcountData& data, const std::vector<std::string>& names) {
  std::vector<std::string> bad;
  for (const std::string& name : names) {
    const auto n = std::count_if(data.kernels.begin(), data.kernels.end(),
                                 [&](const KernelCount& k) { return k.name == name; });
    if (n != 1) bad.push_back(name + ": " + std::to_string(n) + " count lines (want 1)");
  }
  char b[240];
  for (const KernelCount& k : data.kernels) {
    if (!(k.units1 > 0 && k.insn1 > 0 && k.units2 > k.units1 && k.insn2 > k.insn1)) {
      std::snprintf(b, sizeof(b), "%s: want 0 < units1 < units2 and 0 < insn1 < insn2", k.name.c_str());
      bad.push_back(b);
    } else if (std::fabs(k.Fixed()) > 0.05 * k.insn2) {
      std::snprintf(b, sizeof(b), "%s: fixed part %.4g instructions is more than 5%% of %.4g", k.name.c_str(),
                    k.Fixed(), k.insn2);
      bad.push_back(b);
    }
  }
  return bad;
}

bool LoadCpuModel(const std::string& path, CpuModel* cpu, std::string* error) {
  CpuModel c;
  c.source = path;
  bool have[5] = {false, false, false, false, false};
  const bool ok = ReadKeyLines(path, error, [&](int n, const std::string& key, const std::string& rest) {
    const auto bad = [&](const char* want) {
      *error = path + ":" + std::to_string(n) + ": " + key + ": want " + want;
      return false;
    };
    if (key == "name") {
      c.name = rest;
      return true;
    }
    std::vector<double> v;
    if (!ParseNumbers(rest, &v)) return bad("numbers");
    if (key == "clock_hz") {
      if (v.size() != 1 || !(v[0] > 0)) return bad("one positive number");
      c.clock_hz = v[0];
      have[0] = true;
      return true;
    }
    Range* r = nullptr;
    int slot = 0;
    if (key == "ipc_int") {
      r = &c.ipc_int;
      slot = 1;
    } else if (key == "ipc_f64") {
      r = &c.ipc_f64;
      slot = 2;
    } else if (key == "ipc_mem") {
      r = &c.ipc_mem;
      slot = 3;
    } else if (key == "stream_bytes_per_s") {
      r = &c.stream_bytes_per_s;
      slot = 4;
    } else {
      *error = path + ":" + std::to_string(n) + ": unknown key " + key;
      return false;
    }
    if (v.size() != 3 || !(v[0] > 0 && v[0] <= v[1] && v[1] <= v[2])) return bad("low central high, 0 < low <= central <= high");
    *r = Range{v[0], v[1], v[2]};
    have[slot] = true;
    return true;
  });
  if (!ok) return false;
  if (c.name.empty() || !std::all_of(have, have + 5, [](bool h) { return h; })) {
    *error = path + ": want name, clock_hz, ipc_int, ipc_f64, ipc_mem and stream_bytes_per_s";
    return false;
  }
  *cpu = c;
  return true;
}

const char* KernelClass(const std::string& k) {
  if (k == "k_pyramid") return "mem";
  if (k == "k_remap" || k == "k_fast" || k == "k_lk" || k == "k_shift" || k == "k_match" || k == "k_brief") return "int";
  return "f64";  // k_ransac150, k_chol54x*, k_track150, k_ba10x150, k_marg48
}

double KernelBytesPerUnit(const std::string& k) {
  // k_remap, per output pixel: the source rows (each raw byte is read about once) and the
  // output byte written: 2 bytes (STREAM counts read + written, as here); the compact map
  // (rectifier.hpp, 46 kB per camera) stays in the cache. It is not byte-bound (int class),
  // but its bytes still bound it from below.
  if (k == "k_remap") return 1.0 + 1.0;
  // k_pyramid, per output pixel of levels 1..3: level 0 (360 kB, evicted) read once and the
  // outputs written, (W H + units) / units = 4.05 for 752 x 480; the reads of levels 1-2 hit
  // the cache.
  if (k == "k_pyramid") return (752.0 * 480.0 + 118440.0) / 118440.0;
  return 0.0;
}

double IcountNsPerUnit(const KernelCount& k, const CpuModel& cpu, int level) {
  const std::string cls = KernelClass(k.name);
  const Range& ipc = cls == "mem" ? cpu.ipc_mem : (cls == "int" ? cpu.ipc_int : cpu.ipc_f64);
  const double i = level == 0 ? ipc.high : (level == 1 ? ipc.mid : ipc.low);
  const double bw = level == 0 ? cpu.stream_bytes_per_s.high
                               : (level == 1 ? cpu.stream_bytes_per_s.mid : cpu.stream_bytes_per_s.low);
  const double compute_ns = k.PerUnit() / (i * cpu.clock_hz) * 1e9;
  const double memory_ns = KernelBytesPerUnit(k.name) / bw * 1e9;
  return std::max(compute_ns, memory_ns);
}

IcountProjection ProjectIcount(const Report& r, const Target& rate_target, const IcountData& data,
                               const CpuModel& cpu) {
  IcountProjection p;
  p.target = cpu.name;
  for (const KernelResult& k : r.kernels) {
    if (data.Find(k.name) == nullptr) p.missing.push_back(k.name);
  }
  const auto ns = [&](const char* name, int level) {
    const KernelCount* k = data.Find(name);
    return k != nullptr ? IcountNsPerUnit(*k, cpu, level) : 0.0;
  };
  for (const StageResult& s : r.stages) {
    IcountStage st;
    st.name = s.name;
    st.rate_ms = std::max(s.bound_ms, s.worst_ms) * RateFactor(r, rate_target, s.kind);
    p.stages.push_back(st);
  }
  double rate_fe = 0;
  for (IcountStage& st : p.stages) {
    if (st.name.rfind("fe_", 0) == 0 && st.name != "fe_total") rate_fe += st.rate_ms;
  }
  for (IcountStage& st : p.stages) {
    if (st.name == "fe_total") {
      const StageResult* t = FindStage(r, "fe_total");
      st.rate_ms = std::max(rate_fe, t != nullptr ? t->worst_ms * RateFactor(r, rate_target, "int") : 0.0);
    }
  }
  p.rate_frame_ms = ProjectOnto(r, rate_target).frame_ms;
  for (int level = 0; level < 3; ++level) {
    // The rate model's own bound formulas with this model's per-unit costs.
    UnitCosts u;
    u.remap_px = ns("k_remap", level);
    u.pyramid_px = ns("k_pyramid", level);
    u.fast_px = ns("k_fast", level);
    u.lk_call = ns("k_lk", level);
    u.shift_sample = ns("k_shift", level);
    u.zncc_match = ns("k_match", level);
    u.ransac_flop = ns("k_ransac150", level);
    u.reloc = ns("k_brief", level);
    u.bookkeeping_flop = ns("k_chol54x20", level);
    u.tracking_flop = ns("k_track150", level);
    u.ba_flop = ns("k_ba10x150", level);
    u.marg_flop = ns("k_marg48", level);
    internal::FrontendSeries fs;
    internal::ApplyFrontendBounds(u, &fs);
    StageResult tracking, ba, marg, kf;
    const StageResult* src[4] = {FindStage(r, "tracking"), FindStage(r, "window_ba"), FindStage(r, "marginalization"),
                                 FindStage(r, "estimator_keyframe")};
    StageResult* dst[4] = {&tracking, &ba, &marg, &kf};
    for (int i = 0; i < 4; ++i) dst[i]->bound_ops = src[i] != nullptr ? src[i]->bound_ops : 0.0;
    internal::ApplyEstimatorBounds(u, &tracking, &ba, &marg, &kf);
    const StageResult* all[] = {&fs.rectify, &fs.pyramid, &fs.track, &fs.detect, &fs.match, &fs.reject,
                                &fs.total, &tracking, &ba, &marg, &kf};
    const char* names[] = {"fe_rectify", "fe_pyramid", "fe_track", "fe_detect", "fe_match", "fe_reject",
                           "fe_total", "tracking", "window_ba", "marginalization", "estimator_keyframe"};
    for (std::size_t i = 0; i < sizeof(names) / sizeof(names[0]); ++i) {
      for (IcountStage& st : p.stages) {
        if (st.name == names[i]) st.ms[level] = all[i]->bound_ms;
      }
    }
    p.frame_ms[level] = fs.total.bound_ms + kf.bound_ms;
  }
  return p;
}

std::string FormatIcountComparison(const Report& r, const std::string& source_dir) {
  std::ostringstream os;
  char b[400];
  const std::string data_path = source_dir + "/config/icount/aarch64_kernels.txt";
  IcountData data;
  std::string error;
  os << "\ninstruction-count projection (aarch64 instructions counted under qemu x IPC and bandwidth from "
        "published figures; docs/timing_budget.md):\n";
  if (!LoadIcountData(data_path, &data, &error)) {
    os << "  not available: " << error << "\n";
    return os.str();
  }
  std::snprintf(b, sizeof(b), "  counts: %s, commit %s, %s\n", data_path.c_str(), data.commit.c_str(),
                data.date.c_str());
  os << b;
  std::vector<std::string> names;
  for (const KernelResult& k : r.kernels) names.push_back(k.name);
  for (const std::string& m : CheckIcountData(data, names)) os << "  COUNT CHECK FAILED: " << m << "\n";
  const char* targets[] = {"cortex-a72-1.5ghz", "cortex-a53-1.2ghz"};
  std::vector<IcountProjection> ps;
  std::vector<CpuModel> cpus;
  std::vector<Target> rates;
  for (const char* t : targets) {
    Target rt;
    CpuModel cpu;
    if (!LoadTarget(source_dir + "/config/targets/" + t + ".txt", &rt, &error) ||
        !LoadCpuModel(source_dir + "/config/icount/" + t + ".txt", &cpu, &error)) {
      os << "  " << t << ": not available: " << error << "\n";
      continue;
    }
    ps.push_back(ProjectIcount(r, rt, data, cpu));
    cpus.push_back(cpu);
    rates.push_back(rt);
  }
  if (ps.empty()) return os.str();
  os << "  per kernel: instructions/unit (fixed part, % of the larger count) | ns/unit on each target, rate model "
        "vs count model (central) = ratio\n";
  for (const KernelResult& kr : r.kernels) {
    const KernelCount* k = data.Find(kr.name);
    if (k == nullptr) {
      os << "  " << kr.name << ": NO COUNT\n";
      continue;
    }
    std::snprintf(b, sizeof(b), "  %-13s %-4s %10.4g insn/%-6s (fixed %+5.2f%%)", k->name.c_str(),
                  KernelClass(k->name), k->PerUnit(), k->unit.c_str(), 100.0 * k->Fixed() / k->insn2);
    os << b;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      const double rate_ns = kr.upper * RateFactor(r, rates[i], KernelClass(k->name));
      const double ic_ns = IcountNsPerUnit(*k, cpus[i], 1);
      std::snprintf(b, sizeof(b), " | %s %9.4g vs %9.4g = %5.2f", i == 0 ? "A72" : "A53", rate_ns, ic_ns,
                    ic_ns > 0 ? rate_ns / ic_ns : 0.0);
      os << b;
    }
    os << "\n";
  }
  os << "  per stage [ms]: rate model | instruction-count model central [fast end .. slow end]\n";
  std::snprintf(b, sizeof(b), "  %-19s", "stage");
  os << b;
  for (const IcountProjection& p : ps) {
    std::snprintf(b, sizeof(b), " | %-36s", p.target.c_str());
    os << b;
  }
  os << "\n";
  for (std::size_t s = 0; s < ps[0].stages.size(); ++s) {
    std::snprintf(b, sizeof(b), "  %-19s", ps[0].stages[s].name.c_str());
    os << b;
    for (const IcountProjection& p : ps) {
      const IcountStage& st = p.stages[s];
      std::snprintf(b, sizeof(b), " | %8.3f | %8.3f [%8.3f .. %8.3f]", st.rate_ms, st.ms[1], st.ms[0], st.ms[2]);
      os << b;
    }
    os << "\n";
  }
  std::snprintf(b, sizeof(b), "  %-19s", "frame");
  os << b;
  for (const IcountProjection& p : ps) {
    std::snprintf(b, sizeof(b), " | %8.3f | %8.3f [%8.3f .. %8.3f]", p.rate_frame_ms, p.frame_ms[1], p.frame_ms[0],
                  p.frame_ms[2]);
    os << b;
  }
  os << "\n";
  for (const IcountProjection& p : ps) {
    std::snprintf(b, sizeof(b),
                  "  %s: frame %.3f ms (rate model) vs %.3f ms [%.3f .. %.3f] (count model) against a budget of "
                  "%.1f ms: rate/count %.2f\n",
                  p.target.c_str(), p.rate_frame_ms, p.frame_ms[1], p.frame_ms[0], p.frame_ms[2], r.budget_ms,
                  p.frame_ms[1] > 0 ? p.rate_frame_ms / p.frame_ms[1] : 0.0);
    os << b;
  }
  return os.str();
}

}  // namespace swba::timing
