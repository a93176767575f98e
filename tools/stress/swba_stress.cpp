// swba_stress: the real-data stress suite. Every clip found under the data directory
// (kitti_seq1, euroc_v101_micro) goes through swba_replay for every playback variant
// (stride 1/2/3, reverse, palindrome, start 5/10/20, gain 0.5/1.5) in both window modes
// (marginalize, fixed), `--jobs` runs at a time, each with --deterministic so the figures do
// not depend on the machine's load. Prints one Markdown table on stdout, writes
// OUT/stress.json (every run's figures, in matrix order) and OUT/stress.svg (drift per variant);
// each run's own files (trajectory.tum, frames.csv, report.json/.svg, its stdout and
// stderr) go to OUT/stress/<clip>/<mode>/<variant>/. A clip whose folder is absent is skipped
// with a SKIP line. Exit code 0 when every run exited 0, 1 when one failed, 2 on bad usage.
//
//   swba_stress [--replay PATH] [--data DIR] [--out DIR] [--jobs N]
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "stress_chart.hpp"
#include "stress_matrix.hpp"

extern char** environ;

namespace {

using swba::stress::RunResult;

struct Options {
  std::string replay, data, out = "out";
  int jobs = 2;
};

struct Job {
  RunResult* result;
  std::vector<std::string> argv;
  std::string dir;
  pid_t pid = -1;
  std::chrono::steady_clock::time_point started;
};

bool IsDir(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

int MakeDirs(const std::string& path) {
  std::string partial;
  std::stringstream ss(path);
  std::string part;
  if (!path.empty() && path[0] == '/') partial = "/";
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    partial += part + "/";
    if (::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) return -1;
  }
  return 0;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int Usage(const char* message) {
  std::fprintf(stderr, "swba_stress: %s\nusage: swba_stress [--replay PATH] [--data DIR] [--out DIR] [--jobs N (1..16)]\n",
               message);
  return 2;
}

int ParseOptions(int argc, char** argv, Options* o) {
  const std::string self = argv[0];
  const std::size_t slash = self.rfind('/');
  o->replay = (slash == std::string::npos ? std::string(".") : self.substr(0, slash)) + "/swba_replay";
  const char* env = std::getenv("SWBA_DATA_DIR");
  o->data = env != nullptr ? env : "../shared/data";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage(("unknown option or missing value: " + a).c_str());
    const std::string v = argv[++i];
    if (a == "--replay") o->replay = v;
    else if (a == "--data") o->data = v;
    else if (a == "--out") o->out = v;
    else if (a == "--jobs") {
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || n < 1 || n > 16) return Usage(("--jobs " + v + ": accepted 1..16").c_str());
      o->jobs = static_cast<int>(n);
    } else {
      return Usage(("unknown option " + a).c_str());
    }
  }
  if (::access(o->replay.c_str(), X_OK) != 0) return Usage((o->replay + ": not an executable (--replay PATH)").c_str());
  return 0;
}

bool Spawn(Job* job) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, (job->dir + "/stdout.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, (job->dir + "/stderr.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> args;
  for (std::string& s : job->argv) args.push_back(s.data());
  args.push_back(nullptr);
  job->started = std::chrono::steady_clock::now();
  const int rc = posix_spawn(&job->pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0;
}

// Runs the jobs, `parallel` at a time; fills exit codes and figures.
void RunAll(std::vector<Job>* jobs, int parallel) {
  std::size_t next = 0, done = 0, running = 0;
  const std::size_t total = jobs->size();
  while (done < total) {
    while (running < static_cast<std::size_t>(parallel) && next < total) {
      Job& j = (*jobs)[next++];
      if (Spawn(&j)) {
        ++running;
      } else {
        j.result->exit_code = 127;
        ++done;
      }
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) break;
    for (Job& j : *jobs) {
      if (j.pid != pid) continue;
      j.result->exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      swba::stress::ParseReport(ReadAll(j.dir + "/stdout.txt"), j.result);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - j.started).count();
      std::fprintf(stderr, "stress: [%zu/%zu] %s %s %s: exit %d (%.1f s)\n", done + 1, total, j.result->clip.c_str(),
                   j.result->variant.c_str(), j.result->mode.c_str(), j.result->exit_code, s);
      j.pid = -1;
      --running;
      ++done;
    }
  }
}

std::string Cell(const std::string& token, const char* fmt) {
  if (token.empty() || token == "null") return "-";
  char buf[48];
  std::snprintf(buf, sizeof(buf), fmt, std::strtod(token.c_str(), nullptr));
  return buf;
}

void PrintTable(const std::vector<RunResult>& runs) {
  bool short_paths = false;
  std::printf("| clip | variant | mode | frames | drift %% | ATE m | closure %% | step ratio mean | degraded |\n");
  std::printf("|---|---|---|---:|---:|---:|---:|---:|---:|\n");
  for (const RunResult& r : runs) {
    if (r.exit_code != 0) {
      std::printf("| %s | %s | %s | FAILED (exit %d) | | | | | |\n", r.clip.c_str(), r.variant.c_str(), r.mode.c_str(),
                  r.exit_code);
      continue;
    }
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", r.clip.c_str(), r.variant.c_str(), r.mode.c_str(),
                Cell(r.frames, "%.0f").c_str(), r.drift_path_too_short ? "- (short)" : Cell(r.drift_pct, "%.2f").c_str(),
                Cell(r.ate_rmse_m, "%.4f").c_str(), Cell(r.closure_pct, "%.2f").c_str(),
                Cell(r.step_ratio_mean, "%.3f").c_str(), Cell(r.degraded, "%.0f").c_str());
    short_paths = short_paths || r.drift_path_too_short;
  }
  if (short_paths) {
    std::printf("\n- (short): drift not shown, the ground-truth path is under %.2f m (its 10 %% segments would be "
                "under the 1 cm below which a segment is standing still); stress.json keeps the figure.\n",
                swba::stress::kMinDriftPathM);
  }
}

std::string JsonValue(const std::string& token) { return token.empty() ? "null" : token; }

// A JSON string literal (quotes, backslashes and control characters escaped).
std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

void WriteJson(const std::string& path, const Options& o, const std::vector<std::string>& skipped,
               const std::vector<RunResult>& runs) {
  std::ofstream f(path);
  f << "{\"data_dir\": " << Quoted(o.data) << ", \"skipped_clips\": [";
  for (std::size_t i = 0; i < skipped.size(); ++i) f << (i ? ", " : "") << Quoted(skipped[i]);
  f << "], \"runs\": [\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const RunResult& r = runs[i];
    f << "  {\"clip\": \"" << r.clip << "\", \"variant\": \"" << r.variant << "\", \"mode\": \"" << r.mode
      << "\", \"args\": \"" << r.args << "\", \"exit_code\": " << r.exit_code
      << ", \"frames\": " << JsonValue(r.frames) << ", \"keyframes\": " << JsonValue(r.keyframes)
      << ", \"path_length_m\": " << JsonValue(r.path_length_m) << ", \"drift_pct\": " << JsonValue(r.drift_pct)
      << ", \"drift_path_too_short\": " << (r.drift_path_too_short ? "true" : "false")
      << ", \"ate_rmse_m\": " << JsonValue(r.ate_rmse_m) << ", \"closure_pct\": " << JsonValue(r.closure_pct)
      << ", \"step_ratio_mean\": " << JsonValue(r.step_ratio_mean)
      << ", \"step_ratio_median\": " << JsonValue(r.step_ratio_median)
      << ", \"step_rot_err_mean_deg\": " << JsonValue(r.step_rot_err_mean_deg)
      << ", \"degraded\": " << JsonValue(r.degraded) << ", \"reinitialisations\": " << JsonValue(r.reinitialisations)
      << "}" << (i + 1 < runs.size() ? "," : "") << "\n";
  }
  f << "]}\n";
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const int rc = ParseOptions(argc, argv, &o); rc != 0) return rc;
  const auto variants = swba::stress::Variants();
  const auto modes = swba::stress::Modes();
  std::vector<std::string> clips, skipped;
  for (const auto& c : swba::stress::Clips()) {
    if (IsDir(o.data + "/" + c.name)) {
      clips.push_back(c.name);
    } else {
      skipped.push_back(c.name);
      std::printf("stress: SKIP %s: %s/%s not found (clone ../shared beside the checkout or set SWBA_DATA_DIR)\n",
                  c.name.c_str(), o.data.c_str(), c.name.c_str());
    }
  }
  std::vector<RunResult> runs;
  runs.reserve(clips.size() * variants.size() * modes.size());
  std::vector<Job> jobs;
  for (const auto& c : swba::stress::Clips()) {
    if (!IsDir(o.data + "/" + c.name)) continue;
    for (const auto& v : variants) {
      for (const auto& m : modes) {
        RunResult r;
        r.clip = c.name;
        r.variant = v.name;
        r.mode = m;
        for (const std::string& a : v.args) r.args += (r.args.empty() ? "" : " ") + a;
        runs.push_back(r);
        Job j;
        j.result = &runs.back();
        j.dir = o.out + "/stress/" + c.name + "/" + m + "/" + v.name;
        j.argv = {o.replay, c.option, o.data + "/" + c.name, "--mode", m, "--deterministic", "--quiet", "--out", j.dir};
        j.argv.insert(j.argv.end(), v.args.begin(), v.args.end());
        if (MakeDirs(j.dir) != 0) {
          std::fprintf(stderr, "swba_stress: cannot create %s\n", j.dir.c_str());
          return 1;
        }
        jobs.push_back(j);
      }
    }
  }
  RunAll(&jobs, o.jobs);
  PrintTable(runs);
  WriteJson(o.out + "/stress.json", o, skipped, runs);
  const swba::Status s = swba::stress::WriteDriftChart((o.out + "/stress.svg").c_str(), clips, variants, modes, runs);
  if (!s.ok()) std::fprintf(stderr, "swba_stress: %s/stress.svg: %s\n", o.out.c_str(), s.message());
  std::printf("stress: %zu runs, table above; wrote %s/stress.json, %s/stress.svg\n", runs.size(), o.out.c_str(),
              o.out.c_str());
  for (const RunResult& r : runs) {
    if (r.exit_code != 0) return 1;
  }
  return 0;
}
