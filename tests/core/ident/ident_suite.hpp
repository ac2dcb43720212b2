// The identification suite (gen_ident_suite.py): reads its manifest and runs one case through
// the default pipeline (ident::identify with default options: order selected, decimation
// chosen from a first fit, no smoothing; what `motorlab-cli identify` does by default), judged
// on the validation run against the requirement the manifest carries (issue 13): a validation
// fit >= the true plant's fit - 1 point per output, a model that does not grow (no pole with
// Re(s) above 0.1 / the run's length) and the true plant's integrators kept (as many poles
// with |s| < 1 / the run's length). Shared by the fast subset (test_core_ident, IdentSuite)
// and the whole suite (tests/bench/ident/ident_suite).
#pragma once

#include <chrono>
#include <ctime>
#include <complex>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/ident/dataset.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/validate.hpp"
#include "core/model/analysis.hpp"

namespace motorlab::ident::suite {

struct Case {
  std::string name;
  bool fast = false;
  int nx = 0, nu = 0, ny = 0;
  double ts = 0;
  long n = 0;
  int integrators = 0;
  std::string input;
  double noise = 0;
  std::vector<double> true_fit;  // per output [%]
};

inline std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  return out;
}

// The manifest's cases, or empty with `error` set.
inline std::vector<Case> readManifest(const std::string& dir, std::string& error) {
  std::ifstream in(dir + "/manifest.csv");
  std::vector<Case> cases;
  if (!in) {
    error = "cannot open " + dir + "/manifest.csv";
    return cases;
  }
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split(line, ',');
    if (f.size() != 11) {
      error = "manifest line '" + line + "' does not have 11 fields";
      return {};
    }
    Case c;
    c.name = f[0];
    c.fast = f[1] == "1";
    c.nx = std::stoi(f[2]);
    c.nu = std::stoi(f[3]);
    c.ny = std::stoi(f[4]);
    c.ts = std::stod(f[5]);
    c.n = std::stol(f[6]);
    c.integrators = std::stoi(f[7]);
    c.input = f[8];
    c.noise = std::stod(f[9]);
    for (const std::string& v : split(f[10], ';')) c.true_fit.push_back(std::stod(v));
    cases.push_back(c);
  }
  return cases;
}

struct Outcome {
  std::string error;  // set when no model came out (or the data did not load)
  int order = 0;
  int decimation = 1;
  Eigen::VectorXd fit;                // validation fit per output [%]
  int integrators = 0;                // poles with |s| < 1 / T
  double max_growth = 0;              // largest Re(s) [1/s]
  double seconds = 0;                 // identify() alone, wall time
  double cpu_seconds = 0;             // and its CPU time (less moved by other work on the machine)
  std::vector<std::string> failures;  // the requirements not met, each in words
  IdentifyResult result;              // what identify() reported (orders, candidates, notes)
  bool passed() const { return error.empty() && failures.empty(); }
};

// order: 0 = selected (the default pipeline), else fixed (the true order, as Octave's n4sid is
// given in tools/compare_octave.sh).
inline Outcome runCase(const std::string& dir, const Case& c, int order = 0) {
  Outcome o;
  Expected<Dataset> est = readCsv(dir + "/" + c.name + "_est.csv");
  Expected<Dataset> val = readCsv(dir + "/" + c.name + "_val.csv");
  if (!est.ok() || !val.ok()) {
    o.error = !est.ok() ? est.error().message : val.error().message;
    return o;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  IdentifyOptions options;
  options.order = order;
  Expected<IdentifyResult> r = identify(est.value(), options);
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.cpu_seconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  if (!r.ok()) {
    o.error = "no model: " + r.error().message;
    return o;
  }
  o.result = r.value();
  o.order = r->continuous.nx();
  o.decimation = r->decimation;
  Expected<Comparison> cmp = compare(r->discrete(), val->u, val->y);
  if (!cmp.ok()) {
    o.error = "validation: " + cmp.error().message;
    return o;
  }
  o.fit = cmp->fit;
  const double run = static_cast<double>(est->size()) * est->ts;
  const Eigen::VectorXcd p = model::poles(r->continuous);
  o.max_growth = -1e300;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    o.integrators += std::abs(p[i]) < 1.0 / run;
    o.max_growth = std::max(o.max_growth, p[i].real());
  }
  char buf[200];
  for (Eigen::Index i = 0; i < o.fit.size(); ++i) {
    if (cmp->diverged || !(o.fit[i] >= c.true_fit[static_cast<size_t>(i)] - 1.0)) {
      std::snprintf(buf, sizeof(buf),
                    "output %d: validation fit %.2f %% < true plant's %.2f %% - 1",
                    static_cast<int>(i), o.fit[i], c.true_fit[static_cast<size_t>(i)]);
      o.failures.emplace_back(buf);
    }
  }
  if (o.max_growth > 0.1 / run) {
    std::snprintf(buf, sizeof(buf), "a pole at Re(s) = %.3g 1/s grows over the run", o.max_growth);
    o.failures.emplace_back(buf);
  }
  if (o.integrators != c.integrators) {
    std::snprintf(buf, sizeof(buf), "%d integrator-like pole(s) (|s| < %.3g 1/s), the plant has %d",
                  o.integrators, 1.0 / run, c.integrators);
    o.failures.emplace_back(buf);
  }
  return o;
}

}  // namespace motorlab::ident::suite
