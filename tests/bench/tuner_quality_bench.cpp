// Tuner quality benchmark (issue 16, item 5): fronts of every search algorithm on problems
// with known fronts (ZDT1-3, DTLZ2) and, on request, on shipped tuning jobs, at several budgets
// over several seeds. Prints, per problem, budget and algorithm: the mean, worst and best
// hypervolume (share of the true front's where it is known), the spread (best - worst over
// the mean), the coverage between its fronts and NSGA-II's at the same budget and seed
// (C(A, B): the share of B's front points that some point of A's front matches or dominates),
// the points the archive answered, and ratios against NSGA-II measured in the same run.
//
// The test problems go through run_tuning's EvaluateFunction overload, not a simulation: a
// hidden test mode in the job file would let a user tune ZDT1, and the simulations would cost
// minutes where the benchmark needs milliseconds.
//
// An algorithm written A@S runs population algorithm A on the share S of the budget, then gap
// runs (search.population_share); A#P with a population of P (search.population).
// Usage: tuner_quality_bench [--seeds 5] [--budgets 120,600] [--threads 2]
//          [--algorithms crs2,bobyqa,random,nsga2,moead,nspso,nspso@0.5]
//          [--problems zdt1,zdt2,zdt3,dtlz2]
//          [--job scenarios/tune/default.json ...]   (--problems none: the jobs only)
// Built with -DFEEDTUNE_BENCHMARKS=ON (target tuner_quality_bench).

#include "pareto.h"
#include "tune_json.h"
#include "tuner.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace feedtune;

// Free variables of the test problems: as many as the default job's free gains.
constexpr int kVariables = 5;
const double kPi = std::acos(-1.0);

Evaluation point_at(const std::vector<double>& x, ObjectiveVector f) {
  Evaluation e;
  e.x = x;
  e.gains = x;
  e.objectives = std::move(f);
  e.feasible = true;
  e.status = "feasible";
  e.completed_fraction = 1.0;
  return e;
}

double zdt_g(const std::vector<double>& x) {
  double s = 0.0;
  for (std::size_t i = 1; i < x.size(); ++i) s += x[i];
  return 1.0 + 9.0 * s / static_cast<double>(x.size() - 1);
}

/// f1 over g at f0 = x0 on the front (g = 1) and off it.
double zdt_h(const std::string& name, double f0, double g) {
  const double r = f0 / g;
  if (name == "zdt1") return 1.0 - std::sqrt(r);
  if (name == "zdt2") return 1.0 - r * r;
  return 1.0 - std::sqrt(r) - r * std::sin(10.0 * kPi * f0);  // zdt3
}

struct Problem {
  std::string name;
  std::size_t objectives = 2;
  EvaluateFunction evaluate;
  ObjectiveVector reference;
  double true_hypervolume = 0.0;  // 0: unknown (a job)
  std::optional<TuningJob> job;   // a shipped job (its own evaluation)
};

Problem zdt(const std::string& name) {
  Problem p;
  p.name = name;
  p.evaluate = [name](const std::vector<double>& x, int, const std::atomic<bool>*) {
    const double g = zdt_g(x);
    return std::optional<Evaluation>(point_at(x, {x[0], g * zdt_h(name, x[0], g)}));
  };
  p.reference = {1.1, 1.1};
  // The true front (g = 1) sampled finely; its non-dominated part (ZDT3's is disconnected).
  std::vector<ObjectiveVector> front;
  const int samples = 200000;
  for (int i = 0; i <= samples; ++i) {
    const double f0 = static_cast<double>(i) / samples;
    front.push_back({f0, zdt_h(name, f0, 1.0)});
  }
  std::vector<ObjectiveVector> kept;
  for (const int i : non_dominated(front)) kept.push_back(front[static_cast<std::size_t>(i)]);
  p.true_hypervolume = hypervolume(kept, p.reference);
  return p;
}

Problem dtlz2() {
  Problem p;
  p.name = "dtlz2";
  p.objectives = 3;
  p.evaluate = [](const std::vector<double>& x, int, const std::atomic<bool>*) {
    double g = 0.0;
    for (std::size_t i = 2; i < x.size(); ++i) g += (x[i] - 0.5) * (x[i] - 0.5);
    const double a = x[0] * kPi / 2.0, b = x[1] * kPi / 2.0;
    return std::optional<Evaluation>(
        point_at(x, {(1.0 + g) * std::cos(a) * std::cos(b), (1.0 + g) * std::cos(a) * std::sin(b),
                     (1.0 + g) * std::sin(a)}));
  };
  p.reference = {1.1, 1.1, 1.1};
  p.true_hypervolume = 1.1 * 1.1 * 1.1 - kPi / 6.0;  // the unit sphere's octant cut out
  return p;
}

/// "nsga2", "nsga2@0.5" (a population algorithm on half the budget, then gap runs), "nsga2#16"
/// (a population of 16), or both ("nsga2#16@0.5").
void set_algorithm(TuningJob& job, const std::string& spec) {
  const std::size_t at = spec.find('@'), hash = spec.find('#');
  job.search.algorithm = search_algorithm_from_name(spec.substr(0, std::min(at, hash)));
  if (at != std::string::npos) job.search.population_share = std::atof(spec.c_str() + at + 1);
  if (hash != std::string::npos) job.search.population = std::atoi(spec.c_str() + hash + 1);
}

TuningJob test_job(const Problem& p, const std::string& algorithm, int budget, int seed) {
  TuningJob job;
  job.name = p.name;
  std::vector<GainSpec> gains;
  for (int i = 0; i < kVariables; ++i) {
    // fmt, not "x" + std::to_string(i): GCC 12's -Wrestrict misreads that concatenation here.
    gains.push_back(GainSpec{fmt::format("x{}", i), 0.5, 0.0, 1.0, GainScale::kLinear, "", ""});
  }
  job.free_gains = GainVector(gains);
  job.objectives.resize(p.objectives);
  set_algorithm(job, algorithm);
  job.search.front_points = p.objectives == 2 ? 6 : 9;
  job.budget.evaluations = budget;
  job.reference_point = p.reference;
  job.seed = static_cast<std::uint64_t>(seed);
  return job;
}

std::vector<ObjectiveVector> front_of(const TuningResult& r) {
  std::vector<ObjectiveVector> f;
  for (const int i : r.front) f.push_back(r.archive[static_cast<std::size_t>(i)].objectives);
  return f;
}

/// C(a, b): the share of b's points that a point of a matches or dominates.
double coverage(const std::vector<ObjectiveVector>& a, const std::vector<ObjectiveVector>& b) {
  if (b.empty()) return 0.0;
  int covered = 0;
  for (const ObjectiveVector& q : b) {
    covered += std::any_of(a.begin(), a.end(),
                           [&](const ObjectiveVector& p) { return p == q || dominates(p, q); });
  }
  return static_cast<double>(covered) / static_cast<double>(b.size());
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct Cell {
  std::vector<double> hv;
  std::vector<std::vector<ObjectiveVector>> fronts;
  double answered = 0.0;
  double simulated = 0.0;
};

double mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 5, threads = 2;
  std::vector<int> budgets = {120, 600};
  std::vector<std::string> algorithms = {"crs2", "bobyqa", "random", "nsga2", "moead", "nspso"};
  std::vector<std::string> problem_names = {"zdt1", "zdt2", "zdt3", "dtlz2"};
  std::vector<std::string> jobs;
  const char* usage =
      "usage: tuner_quality_bench [--seeds N] [--budgets B,...] [--threads N] [--algorithms "
      "A,...] [--problems zdt1,zdt2,zdt3,dtlz2|none] [--job FILE ...]\n";
  // A count option's value: a whole number >= 1, else the usage error (exit 2).
  const auto count = [&](const std::string& key, const std::string& value) {
    char* end = nullptr;
    const long n = std::strtol(value.c_str(), &end, 10);
    if (value.empty() || *end != '\0' || n < 1 || n > 1000000) {
      std::fprintf(stderr, "tuner_quality_bench: %s %s: must be a whole number >= 1\n%s",
                   key.c_str(), value.c_str(), usage);
      std::exit(2);
    }
    return static_cast<int>(n);
  };
  for (int i = 1; i < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--help" || key == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    if (i + 1 == argc) {
      std::fprintf(stderr, "tuner_quality_bench: %s needs a value\n%s", key.c_str(), usage);
      return 2;
    }
    const std::string value = argv[i + 1];
    if (key == "--seeds") {
      seeds = count(key, value);
    } else if (key == "--threads") {
      threads = count(key, value);
    } else if (key == "--budgets") {
      budgets.clear();
      for (const std::string& b : split(value)) budgets.push_back(count(key, b));
    } else if (key == "--algorithms") {
      algorithms = split(value);
    } else if (key == "--problems") {
      problem_names = split(value);
    } else if (key == "--job") {
      jobs.push_back(value);
    } else {
      std::fprintf(stderr, "tuner_quality_bench: unknown option %s\n%s", key.c_str(), usage);
      return 2;
    }
  }
  std::vector<Problem> problems;
  for (const std::string& name : problem_names) {
    if (name == "dtlz2") {
      problems.push_back(dtlz2());
    } else if (name == "zdt1" || name == "zdt2" || name == "zdt3") {
      problems.push_back(zdt(name));
    } else if (name != "none") {
      std::fprintf(stderr, "tuner_quality_bench: unknown problem %s\n", name.c_str());
      return 2;
    }
  }
  for (const std::string& file : jobs) {
    Problem p;
    p.job = load_tuning_job(file);
    p.name = p.job->name;
    p.objectives = p.job->objectives.size();
    problems.push_back(std::move(p));
  }
  std::printf("tuner quality: %d seeds, %d threads, %d variables on the test problems\n", seeds,
              threads, kVariables);
  for (const Problem& p : problems) {
    std::map<std::pair<int, std::string>, Cell> cells;
    for (const int budget : budgets) {
      for (const std::string& algorithm : algorithms) {
        Cell& cell = cells[{budget, algorithm}];
        for (int seed = 1; seed <= seeds; ++seed) {
          TuningOptions options;
          options.threads = threads;
          TuningResult r;
          if (p.job) {
            TuningJob job = *p.job;
            set_algorithm(job, algorithm);
            job.budget.evaluations = budget;
            job.seed = static_cast<std::uint64_t>(seed);
            r = run_tuning(job, options);
          } else {
            r = run_tuning(test_job(p, algorithm, budget, seed), p.evaluate, options);
          }
          cell.hv.push_back(r.hypervolume);
          cell.fronts.push_back(front_of(r));
          cell.answered += r.archive_hits / static_cast<double>(seeds);
          cell.simulated += static_cast<double>(r.archive.size() - 1) / static_cast<double>(seeds);
        }
      }
    }
    const double truth = p.true_hypervolume;
    std::printf("\n%s (%zu objectives)%s\n", p.name.c_str(), p.objectives,
                truth > 0.0 ? (" true hypervolume " + std::to_string(truth)).c_str()
                            : ", declared-scale hypervolume");
    std::printf("%6s %-8s %9s %9s %9s %7s %9s %9s %8s %8s %9s\n", "budget", "algorithm",
                truth > 0.0 ? "mean/true" : "mean", "worst", "best", "spread", "C(A,nsga)",
                "C(nsga,A)", "answered", "simulated", "/nsga2@5x");
    for (const int budget : budgets) {
      for (const std::string& algorithm : algorithms) {
        const Cell& cell = cells[{budget, algorithm}];
        const double m = mean(cell.hv);
        const double worst = *std::min_element(cell.hv.begin(), cell.hv.end());
        const double best = *std::max_element(cell.hv.begin(), cell.hv.end());
        const double scale = truth > 0.0 ? truth : 1.0;
        double c_an = NAN, c_na = NAN;
        const auto nsga = cells.find({budget, "nsga2"});
        if (nsga != cells.end() && !nsga->second.fronts.empty()) {
          std::vector<double> an, na;
          for (std::size_t s = 0; s < cell.fronts.size(); ++s) {
            an.push_back(coverage(cell.fronts[s], nsga->second.fronts[s]));
            na.push_back(coverage(nsga->second.fronts[s], cell.fronts[s]));
          }
          c_an = mean(an);
          c_na = mean(na);
        }
        // Against NSGA-II at five times the budget (the target), when it was run.
        const auto five = cells.find({5 * budget, "nsga2"});
        const double ratio = five != cells.end() ? m / mean(five->second.hv) : NAN;
        std::printf("%6d %-8s %9.4f %9.4f %9.4f %7.3f %9.3f %9.3f %8.1f %8.1f %9.4f\n", budget,
                    algorithm.c_str(), m / scale, worst / scale, best / scale,
                    m != 0.0 ? (best - worst) / m : 0.0, c_an, c_na, cell.answered, cell.simulated,
                    ratio);
      }
    }
  }
  return 0;
}
