// EMPS side by side with Octave's n4sid (tools/compare_octave_n4sid.sh runs both).
//   ident_compare DATA_DIR [OUT_DIR]
// Prints, per rate (1 kHz, 50 Hz after anti-alias decimation) and order 2..4, the time and
// the validation fit of our subspace estimate and of subspace + PEM (the force offset estimated
// with the dynamics); with OUT_DIR, writes the data for the Octave side (decimated, the
// estimation run's mean force removed, since n4sid has no offset term).
#include <chrono>
#include <cstdio>
#include <string>

#include "core/ident/identify.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"

namespace ident = motorlab::ident;

namespace {

bool load(const std::string& path, ident::Dataset& d) {
  ident::CsvOptions o;
  o.time_column = "time_s";
  o.input_columns = {"force_in_N"};
  o.output_columns = {"position_m"};
  auto r = ident::readCsv(path, o);
  if (!r.ok()) {
    std::fprintf(stderr, "%s\n", r.error().message.c_str());
    return false;
  }
  d = r.value();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DATA_DIR [OUT_DIR]\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  ident::Dataset est0, val0;
  if (!load(dir + "/emps_estimation.csv", est0) || !load(dir + "/emps_validation.csv", val0))
    return 1;
  for (int q : {1, 20}) {
    ident::Dataset est = est0, val = val0;
    if (q > 1) {
      auto e = ident::decimateDataset(est0, q);
      auto v = ident::decimateDataset(val0, q);
      if (!e.ok() || !v.ok()) return 1;
      est = e.value();
      val = v.value();
    }
    // Ours estimates the force offset with the dynamics from the raw runs; n4sid has no offset
    // term, so the Octave side gets the runs with the estimation run's mean force removed.
    if (argc > 2) {
      ident::Dataset oe = est, ov = val;
      const double mu = est.u.mean();
      oe.u.array() -= mu;
      ov.u.array() -= mu;
      const std::string tag = q == 1 ? "1khz" : "50hz";
      if (ident::writeCsv(oe, std::string(argv[2]) + "/est_" + tag + ".csv").code !=
              motorlab::ErrorCode::kOk ||
          ident::writeCsv(ov, std::string(argv[2]) + "/val_" + tag + ".csv").code !=
              motorlab::ErrorCode::kOk) {
        std::fprintf(stderr, "cannot write to %s\n", argv[2]);
        return 1;
      }
    }
    for (int order = 2; order <= 4; ++order) {
      for (bool refine : {false, true}) {
        ident::IdentifyOptions io;
        io.order = order;
        io.refine = refine;
        io.estimate_input_offset = true;
        const auto t0 = std::chrono::steady_clock::now();
        auto r = ident::identify(est, io);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        if (!r.ok()) {
          std::printf("ours  %-14s %s order %d: %s\n", refine ? "subspace+PEM" : "subspace",
                      q == 1 ? "1kHz" : "50Hz", order, r.error().message.c_str());
          continue;
        }
        auto c = ident::compare(r->discrete(), val.u.colwise() - r->input_offset, val.y);
        std::printf("ours  %-14s %s order %d: time %8.1f ms  validation fit %7.2f %%%s\n",
                    refine ? "subspace+PEM" : "subspace", q == 1 ? "1kHz" : "50Hz", order, ms,
                    c.ok() ? c->fit[0] : -1e9, c.ok() && c->diverged ? " (diverged)" : "");
      }
    }
  }
  return 0;
}
