// The mission campaign (issue 20; docs/campaign.md): M seeded random closed-loop
// missions (mission.cpp draws them, mission_loop.hpp flies them) spread over
// --threads worker threads. Each mission runs in a forked child process so that
// an exception, a signal or an abort is counted as a crash of that mission, not
// the end of the campaign; the child hands its MissionResult back through a pipe.
//
// Output in --out DIR: campaign.csv (one row per mission), campaign_losses.csv
// (one row per target loss), and the final line
//   summary: missions=... crashes=... nonfinite=... bound_violations=...
//            distance_violations=... lost_events=... regained_within_3s_percent=...
// and "result: pass" or "result: fail ...". Exit status 1 if any mission
// crashed, commanded a non-finite value or left a
// rotor bound; with --check also on any distance violation (deeper than
// --distance-tolerance, default 0) or any bad input not answered by its status.
// SIGINT/SIGTERM stop handing out missions: the missions in flight finish and
// the summary covers those done.

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "mission.hpp"

namespace {

using namespace cotrack_campaign;

struct CampaignOptions {
  int missions = 100;
  int first = 0;  ///< index of the first mission flown
  std::string dump_qp;  ///< --dump-qp DIR (MissionSpec::dump_qp_dir)
  std::string out = "out/campaign";
  unsigned long long seed = 1;
  bool short_run = false;
  bool check = false;
  int threads = 0;  ///< 0: std::thread::hardware_concurrency()
  double duration = 0;  ///< 0: 20 s, --short 5 s
  double distance_tolerance = 0;  ///< --check fails on distance violations deeper than this [m]
  double back_off = MissionSpec{}.distance_back_off;  ///< --back-off M (MissionSpec::distance_back_off)
  double closing_back_off = MissionSpec{}.distance_closing_back_off;  ///< --closing-back-off K
  double observer_time_constant = MissionSpec{}.observer_time_constant;  ///< --observer S
  unsigned nominal = 0;  ///< --nominal GROUPS (NominalGroup bits, make_nominal)
  TestFault fault = TestFault::None;
};

[[noreturn]] void usage(const char* argv0, int code) {
  std::printf("Randomised closed-loop mission campaign (issue 20, docs/campaign.md)\n\n"
              "usage: %s [--missions M] [--first I] [--out DIR] [--seed S] [--short] [--check] [--threads T]\n"
              "          [--duration SECONDS] [--distance-tolerance M] [--back-off M] [--closing-back-off K]\n"
              "          [--observer S] [--nominal GROUPS] [--dump-qp DIR] [--fault KIND]\n"
              "  --missions M   number of missions (default 100)\n"
              "  --first I      fly missions I .. I+M-1 of the seed (default 0)\n"
              "  --out DIR      output folder (default out/campaign)\n"
              "  --seed S       campaign seed (default 1); mission i is the same for the same S\n"
              "  --short        5 s missions instead of 20 s\n"
              "  --check        also fail on distance violations and unanswered bad inputs\n"
              "  --threads T    worker threads (default: the machine's cores)\n"
              "  --duration S   simulated seconds per mission (overrides --short)\n"
              "  --distance-tolerance M  --check fails only on distance violations deeper than M [m]\n"
              "                 (default 0; the summary counts every violation either way)\n"
              "  --back-off M   the NMPC's distance rows plan M beyond d_min and the obstacle margin\n"
              "                 (default 0.1 m; violations are counted against d_min)\n"
              "  --closing-back-off K  and K v^2 more for two closing at v [s^2/m] (default 0.04)\n"
              "  --observer S   offset-free MPC: estimate each agent's wind and model error with this\n"
              "                 time constant [s] and plan with it (default 1; 0: off)\n"
              "  --nominal G,..  fly the same missions with these drawn groups reset to nominal:\n"
              "                 scales (mass, inertia, rotor coefficients), lag, wind, sensors, injections\n"
              "  --dump-qp DIR  write the QPs of each mission's first capped or failed steps to DIR\n"
              "  --fault KIND   test only: throw|abort|segfault|nonfinite|bound|distance|unanswered in every\n"
              "                 third mission, to see the campaign isolate and count it\n",
              argv0);
  std::exit(code);
}

CampaignOptions parse(int argc, char** argv) {
  CampaignOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(argv[0], 2);
      return argv[++i];
    };
    if (a == "--help" || a == "-h") usage(argv[0], 0);
    else if (a == "--missions") o.missions = std::atoi(value().c_str());
    else if (a == "--first") o.first = std::atoi(value().c_str());
    else if (a == "--dump-qp") o.dump_qp = value();
    else if (a == "--out") o.out = value();
    else if (a == "--seed") o.seed = std::strtoull(value().c_str(), nullptr, 10);
    else if (a == "--short") o.short_run = true;
    else if (a == "--check") o.check = true;
    else if (a == "--threads") o.threads = std::atoi(value().c_str());
    else if (a == "--duration") o.duration = std::strtod(value().c_str(), nullptr);
    else if (a == "--distance-tolerance") o.distance_tolerance = std::strtod(value().c_str(), nullptr);
    else if (a == "--back-off") o.back_off = std::strtod(value().c_str(), nullptr);
    else if (a == "--closing-back-off") o.closing_back_off = std::strtod(value().c_str(), nullptr);
    else if (a == "--observer") o.observer_time_constant = std::strtod(value().c_str(), nullptr);
    else if (a == "--nominal") {
      const std::string list = value() + ",";
      for (std::size_t start = 0, comma; (comma = list.find(',', start)) != std::string::npos; start = comma + 1) {
        const std::string g = list.substr(start, comma - start);
        if (g == "scales") o.nominal |= kNominalScales;
        else if (g == "lag") o.nominal |= kNominalLag;
        else if (g == "wind") o.nominal |= kNominalWind;
        else if (g == "sensors") o.nominal |= kNominalSensors;
        else if (g == "injections") o.nominal |= kNominalInjections;
        else usage(argv[0], 2);
      }
    }
    else if (a == "--fault") {
      const std::string f = value();
      if (f == "throw") o.fault = TestFault::Throw;
      else if (f == "abort") o.fault = TestFault::Abort;
      else if (f == "segfault") o.fault = TestFault::Segfault;
      else if (f == "nonfinite") o.fault = TestFault::NonfiniteCommand;
      else if (f == "bound") o.fault = TestFault::BoundViolation;
      else if (f == "distance") o.fault = TestFault::DistanceViolation;
      else if (f == "unanswered") o.fault = TestFault::UnansweredInput;
      else usage(argv[0], 2);
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      usage(argv[0], 2);
    }
  }
  if (o.duration <= 0) o.duration = o.short_run ? 5.0 : 20.0;
  if (o.threads <= 0) o.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (o.missions < 1 || o.first < 0 || !std::isfinite(o.duration) || !(o.distance_tolerance >= 0) ||
      !(o.back_off >= 0) || !std::isfinite(o.back_off) || !(o.closing_back_off >= 0) ||
      !std::isfinite(o.closing_back_off) || !(o.observer_time_constant >= 0) ||
      !std::isfinite(o.observer_time_constant))
    usage(argv[0], 2);
  return o;
}

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }

/// Runs the mission in the child: its result, or the exception it threw, goes
/// to `fd`. Only a signal or an exit leaves nothing (the parent sees why).
[[noreturn]] void child_main(const MissionSpec& spec, int fd) {
  std::signal(SIGINT, SIG_IGN);  // the parent decides when to stop
  std::signal(SIGTERM, SIG_DFL);
  alarm(900);                    // a hung mission ends as a SIGALRM crash
  MissionResult r;
  r.index = spec.index;
  r.seed = spec.seed;
  r.team = spec.team;
  try {
    if (spec.fault == TestFault::Throw) throw std::runtime_error("test fault: thrown");
    if (spec.fault == TestFault::Abort) std::abort();
    if (spec.fault == TestFault::Segfault) std::raise(SIGSEGV);
    r = fly_mission(spec);
  } catch (const std::exception& e) {
    r.crash = CrashKind::Exception;
    std::snprintf(r.crash_what, sizeof r.crash_what, "%s", e.what());
  } catch (...) {
    r.crash = CrashKind::Exception;
    std::snprintf(r.crash_what, sizeof r.crash_what, "non-standard exception");
  }
  const char* p = reinterpret_cast<const char*>(&r);
  std::size_t left = sizeof r;
  while (left > 0) {
    const ssize_t n = write(fd, p, left);
    if (n <= 0) _exit(3);
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  _exit(0);
}

/// Flies one mission in a forked child and reads its result; a child that dies
/// (signal, exit without a result) is a crash of that mission.
MissionResult run_isolated(const MissionSpec& spec) {
  MissionResult r;
  r.index = spec.index;
  r.seed = spec.seed;
  r.team = spec.team;
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(fds[0]);
    child_main(spec, fds[1]);
  }
  close(fds[1]);
  MissionResult got;
  char* p = reinterpret_cast<char*>(&got);
  std::size_t have = 0;
  while (have < sizeof got) {
    const ssize_t n = read(fds[0], p + have, sizeof got - have);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    have += static_cast<std::size_t>(n);
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) {
    r.crash = CrashKind::Signal;
    r.crash_code = WTERMSIG(status);
    std::snprintf(r.crash_what, sizeof r.crash_what, "%s", strsignal(WTERMSIG(status)));
    return r;
  }
  if (have != sizeof got) {
    r.crash = CrashKind::NoResult;
    return r;
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) != 0 && got.crash == CrashKind::None) {
    got.crash = CrashKind::Exit;
    got.crash_code = WEXITSTATUS(status);
  }
  return got;
}

std::string cpu_name() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  return "unknown";
}

const char* kStatusNames[kStatusKinds] = {"ok",           "qp_iteration_limit", "qp_inaccurate",  "qp_failed",
                                          "invalid_state", "invalid_covariance", "invalid_target", "numerical_failure"};

void write_csv(const std::string& path, const std::vector<MissionResult>& results) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  std::fprintf(f,
               "mission,seed,team,agents,crash,crash_code,crash_what,steps,nonfinite_commands,bound_violations,"
               "max_plan_force_violation,max_plan_rate_violation,d_min,min_agent_distance,min_obstacle_clearance,"
               "distance_violation_steps,max_distance_violation,max_plan_distance_slack,distance_relaxed_steps,"
               "distance_dropped_steps,plan_resets,lost_events,regained_within_3s,censored_losses,"
               "max_regain_s,visible_fraction,trP_p50,trP_p90,trP_max,rms_estimate_error,step_us_p50,step_us_p99,"
               "step_us_max,injections,injections_unanswered,plant_failures");
  for (const char* s : kStatusNames) std::fprintf(f, ",status_%s", s);
  std::fprintf(f, ",qp_failed_infeasible,qp_failed_numerical,qp_failed_other");
  std::fprintf(f, ",static_target,max_target_speed,wind_force,latency_max,dropout_max,outlier_probability,"
                  "position_noise,mass_scale_min,mass_scale_max,rotor_time_constant_max,obstacles\n");
  for (const MissionResult& r : results) {
    std::string what = r.crash_what;
    std::replace(what.begin(), what.end(), ',', ';');
    std::replace(what.begin(), what.end(), '\n', ' ');
    std::fprintf(f, "%d,%llu,%s,%d,%s,%d,%s,%d,%d,%d,%.6g,%.6g,%.3f,%.6g,%.6g,%d,%.6g,%.6g,%d,%d,%d,%d,%d,%d,%.3f,%.4f,%.6g,%.6g,%.6g,"
                    "%.6g,%.1f,%.1f,%.1f,%d,%d,%d",
                 r.index, static_cast<unsigned long long>(r.seed), to_string(r.team), team_size(r.team),
                 to_string(r.crash), r.crash_code, what.c_str(), r.steps, r.nonfinite_commands, r.bound_violations,
                 r.max_plan_force_violation, r.max_plan_rate_violation, r.d_min_agents, r.min_agent_distance,
                 r.min_obstacle_clearance, r.distance_violation_steps, r.max_distance_violation,
                 r.max_plan_distance_slack, r.distance_relaxed_steps, r.distance_dropped_steps, r.plan_resets,
                 r.lost_events, r.regained_within_3s, r.censored_losses, r.max_regain_s, r.visible_fraction,
                 r.trP_p50, r.trP_p90, r.trP_max, r.rms_estimate_error, r.step_us_p50, r.step_us_p99, r.step_us_max,
                 r.injections, r.injections_unanswered, r.plant_failures);
    for (int s : r.statuses) std::fprintf(f, ",%d", s);
    std::fprintf(f, ",%d,%d,%d", r.qp_failed_infeasible, r.qp_failed_numerical, r.qp_failed_other);
    std::fprintf(f, ",%d,%.3f,%.3f,%.4f,%.3f,%.4f,%.4f,%.3f,%.3f,%.4f,%d\n", r.static_target, r.max_target_speed,
                 r.wind_force, r.latency_max, r.dropout_max, r.outlier_probability, r.position_noise, r.mass_scale_min,
                 r.mass_scale_max, r.rotor_time_constant_max, r.obstacles);
  }
  std::fclose(f);
}

void write_losses(const std::string& path, const std::vector<MissionResult>& results) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "mission,team,regain_s,regained\n");
  for (const MissionResult& r : results)
    for (int i = 0; i < r.losses_recorded; ++i) {
      const float s = r.regain_s[static_cast<std::size_t>(i)];
      std::fprintf(f, "%d,%s,%.3f,%d\n", r.index, to_string(r.team), s, s >= 0 ? 1 : 0);
    }
  std::fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  const CampaignOptions opt = parse(argc, argv);
  std::error_code ec;
  std::filesystem::create_directories(opt.out, ec);
  if (!opt.dump_qp.empty()) std::filesystem::create_directories(opt.dump_qp, ec);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);

  std::vector<MissionResult> results(static_cast<std::size_t>(opt.missions));
  std::vector<char> done_flag(static_cast<std::size_t>(opt.missions), 0);
  std::atomic<int> next{0}, done{0};
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

  std::vector<std::thread> workers;
  for (int w = 0; w < opt.threads; ++w)
    workers.emplace_back([&] {
      for (int i = next++; i < opt.missions && !g_stop.load(); i = next++) {
        MissionSpec spec = draw_mission(opt.seed, opt.first + i, opt.duration);
        spec.dump_qp_dir = opt.dump_qp;
        spec.distance_back_off = opt.back_off;
        spec.distance_closing_back_off = opt.closing_back_off;
        spec.observer_time_constant = opt.observer_time_constant;
        make_nominal(spec, opt.nominal);
        if (opt.fault != TestFault::None && i % 3 == 0) {
          spec.fault = opt.fault;
          if (spec.fault == TestFault::UnansweredInput) {
            spec.injections.clear();
            spec.injections.emplace_back(5, Injection::NanState);
          }
        }
        results[static_cast<std::size_t>(i)] = run_isolated(spec);
        done_flag[static_cast<std::size_t>(i)] = 1;
        ++done;
      }
    });
  // Progress on stderr every few seconds while the workers fly.
  std::thread progress([&] {
    double last = 0;
    while (done.load() < opt.missions && !(g_stop.load() && next.load() >= opt.missions)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      const double t = elapsed();
      if (t - last < 5.0) continue;
      last = t;
      const int d = done.load();
      const double rate = d / t;
      std::fprintf(stderr, "campaign: %d/%d missions, %.2f missions/s, %.0f s left\n", d, opt.missions, rate,
                   rate > 0 ? (opt.missions - d) / rate : 0.0);
      if (g_stop.load()) break;
    }
  });
  for (std::thread& t : workers) t.join();
  progress.join();
  const double wall = elapsed();

  std::vector<MissionResult> flown;
  for (std::size_t i = 0; i < results.size(); ++i)
    if (done_flag[i]) flown.push_back(results[i]);
  write_csv((std::filesystem::path(opt.out) / "campaign.csv").string(), flown);
  write_losses((std::filesystem::path(opt.out) / "campaign_losses.csv").string(), flown);

  long crashes = 0, nonfinite = 0, bounds = 0, distance = 0, distance_beyond_tolerance = 0, lost = 0, regained = 0,
       censored = 0, injections = 0, unanswered = 0, tracked_ok = 0, plant_failures = 0, failed_infeasible = 0,
       failed_numerical = 0, failed_other = 0;
  std::array<long, kStatusKinds> statuses{};
  std::vector<double> trp50, trp90, us50, us99, regains;
  double us_max = 0, max_distance_violation = 0;
  for (const MissionResult& r : flown) {
    if (r.crash != CrashKind::None) {
      ++crashes;
      std::fprintf(stderr, "campaign: mission %d (%s) crashed: %s %d %s\n", r.index, to_string(r.team),
                   to_string(r.crash), r.crash_code, r.crash_what);
      continue;
    }
    nonfinite += r.nonfinite_commands;
    bounds += r.bound_violations;
    distance += r.distance_violation_steps > 0 ? 1 : 0;
    distance_beyond_tolerance += r.max_distance_violation > opt.distance_tolerance ? 1 : 0;
    max_distance_violation = std::max(max_distance_violation, r.max_distance_violation);
    lost += r.lost_events;
    regained += r.regained_within_3s;
    censored += r.censored_losses;
    injections += r.injections;
    unanswered += r.injections_unanswered;
    plant_failures += r.plant_failures;
    failed_infeasible += r.qp_failed_infeasible;
    failed_numerical += r.qp_failed_numerical;
    failed_other += r.qp_failed_other;
    tracked_ok += r.regained_within_3s == r.lost_events - r.censored_losses ? 1 : 0;
    for (int s = 0; s < kStatusKinds; ++s) statuses[static_cast<std::size_t>(s)] += r.statuses[static_cast<std::size_t>(s)];
    trp50.push_back(r.trP_p50);
    trp90.push_back(r.trP_p90);
    us50.push_back(r.step_us_p50);
    us99.push_back(r.step_us_p99);
    us_max = std::max(us_max, r.step_us_max);
    for (int i = 0; i < r.losses_recorded; ++i)
      if (r.regain_s[static_cast<std::size_t>(i)] >= 0) regains.push_back(r.regain_s[static_cast<std::size_t>(i)]);
  }
  const long resolved = lost - censored;
  const long completed = static_cast<long>(flown.size()) - crashes;
  std::printf("statuses:");
  for (int s = 0; s < kStatusKinds; ++s) std::printf(" %s=%ld", kStatusNames[s], statuses[static_cast<std::size_t>(s)]);
  std::printf(" (qp_failed: infeasible=%ld numerical_failure=%ld other=%ld)\n", failed_infeasible, failed_numerical,
              failed_other);
  std::printf("campaign: %zu of %d missions of %.0f s in %.1f s on %d threads (%s), %.3f missions/s\n", flown.size(),
              opt.missions, opt.duration, wall, opt.threads, cpu_name().c_str(), flown.size() / wall);
  std::printf("summary: missions=%zu crashes=%ld nonfinite=%ld bound_violations=%ld distance_violations=%ld "
              "lost_events=%ld regained_within_3s_percent=%.1f censored_losses=%ld tracking_success_percent=%.1f "
              "injections=%ld injections_unanswered=%ld plant_failures=%ld trP_p50_median=%.3g trP_p90_p99=%.3g "
              "regain_s_p50=%.2f regain_s_p90=%.2f step_us_p50_median=%.0f step_us_p99_p99=%.0f step_us_max=%.0f "
              "max_distance_violation_m=%.4f duration_s=%.0f missions_per_s=%.3f threads=%d requested=%d\n",
              flown.size(), crashes, nonfinite, bounds, distance, lost,
              resolved > 0 ? 100.0 * static_cast<double>(regained) / static_cast<double>(resolved) : 100.0, censored,
              completed > 0 ? 100.0 * static_cast<double>(tracked_ok) / static_cast<double>(completed) : 0.0,
              injections, unanswered, plant_failures, nearest_rank_percentile(trp50, 50),
              nearest_rank_percentile(trp90, 99), nearest_rank_percentile(regains, 50),
              nearest_rank_percentile(regains, 90), nearest_rank_percentile(us50, 50),
              nearest_rank_percentile(us99, 99), us_max,
              max_distance_violation, opt.duration, flown.size() / wall, opt.threads, opt.missions);
  bool fail = crashes > 0 || nonfinite > 0 || bounds > 0;
  if (opt.check) fail = fail || distance_beyond_tolerance > 0 || unanswered > 0;
  // On stdout right after the summary, so that a test can match both in one pattern.
  std::printf("result: %s\n", fail ? "fail (zero-tolerance check)" : "pass");
  return fail ? 1 : 0;
}
