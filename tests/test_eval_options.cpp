// swba_eval's command line: the options reach their fields, bad values are exit code 2 with
// one line naming the option and what it accepts.
#include <string>
#include <vector>

#include "eval_options.hpp"
#include "test_support.hpp"

using namespace swba;
using swba::tools::EvalOptions;

namespace {

int Parse(std::vector<const char*> args, EvalOptions* o, std::string* error) {
  args.insert(args.begin(), "swba_eval");
  return tools::ParseEvalOptions(static_cast<int>(args.size()), args.data(), o, error);
}

}  // namespace

TEST_CASE("eval options: every option reaches its field") {
  EvalOptions o;
  std::string e;
  REQUIRE(Parse({"gt.txt", "--align", "7dof", "est.txt", "--delta", "10", "--gt-format", "euroc", "--est-format",
                 "tum", "--match", "time", "--max-dt", "0.02", "--json", "o.json", "--svg", "o.svg", "--plane", "xy",
                 "--quiet"},
                &o, &e) == 0);
  CHECK(std::string(o.gt_path) == "gt.txt");
  CHECK(std::string(o.est_path) == "est.txt");
  CHECK(o.align == report::AlignMode::kSim3);
  CHECK(o.delta_frames == 10);
  CHECK(o.gt_format == report::TrajectoryFormat::kEuroc);
  CHECK(o.est_format == report::TrajectoryFormat::kTum);
  CHECK(o.match == report::MatchMode::kTime);
  CHECK(o.max_dt_s == 0.02);
  CHECK(std::string(o.json_path) == "o.json");
  CHECK(std::string(o.svg_path) == "o.svg");
  CHECK(std::string(o.plane) == "xy");
  CHECK(o.quiet);
  EvalOptions d;
  REQUIRE(Parse({"a", "b"}, &d, &e) == 0);
  CHECK(d.align == report::AlignMode::kNone);
  CHECK(d.delta_frames == 1);
  CHECK(d.max_dt_s == 0.01);
}

TEST_CASE("eval options: bad values exit 2 naming what is accepted") {
  EvalOptions o;
  std::string e;
  CHECK(Parse({"a"}, &o, &e) == 2);
  CHECK(e == "needs the ground-truth file and the estimate file");
  CHECK(Parse({"a", "b", "c"}, &o, &e) == 2);
  CHECK(Parse({"a", "b", "--delta", "100001"}, &o, &e) == 2);
  CHECK(e == "--delta 100001: accepted: an integer in [1, 100000]");
  CHECK(Parse({"a", "b", "--delta", "3x"}, &o, &e) == 2);
  CHECK(Parse({"a", "b", "--max-dt", "-1"}, &o, &e) == 2);
  CHECK(e == "--max-dt -1: accepted: a number of seconds in [0, 1]");
  CHECK(Parse({"a", "b", "--gt-format", "csv"}, &o, &e) == 2);
  CHECK(e == "--gt-format csv: accepted: auto, kitti, tum, euroc");
  CHECK(Parse({"a", "b", "--match", "index"}, &o, &e) == 2);
  CHECK(Parse({"a", "b", "--plane", "xw"}, &o, &e) == 2);
  CHECK(Parse({"a", "b", "--svg"}, &o, &e) == 2);
  CHECK(e == "--svg needs a value (or is unknown)");
  CHECK(Parse({"--help"}, &o, &e) == 2);
  CHECK(e.empty());
}
