// Strategy 3 of a study (effective_model/, peridynamics/effective_model.h): per random case,
// the calibration of one deterministic nonlocal model on the calibration set of realizations,
// then its checks against the independent set and the other speeds' ensembles, beside the naive
// run. Every rank takes part (each evaluation is one run decomposed over MPI_COMM_WORLD, so the
// ranks make the same decisions and end with the same results); rank 0 reports.
#include "periscale/core/errors.h"
#include "periscale/core/hash.h"
#include "periscale/core/hdf5_io.h"

#include "realization_file.h"
#include "study_run.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace periscale::workflows::detail {

using namespace periscale::peridynamics;

namespace {

Observables observables_of(const Loaded& l) {
  Observables o;
  o.history_vx = l.history_vx;
  o.wave_speed = l.wave_speed;
  o.bulk_front_speed = l.bulk_front;
  o.column_damage = l.damage;
  return o;
}

// Student-t summaries of the scalar observables of a set (failed fits left out)
void summarize_set(const std::vector<Observables>& set, EffectiveCheck& k) {
  std::vector<double> w, f, d;
  for (const auto& o : set) {
    if (std::isfinite(o.wave_speed)) w.push_back(o.wave_speed);
    if (std::isfinite(o.bulk_front_speed)) f.push_back(o.bulk_front_speed);
    d.push_back(o.column_damage);
  }
  k.wave = randomfields::summarize(w);
  k.front = randomfields::summarize(f);
  k.damage = randomfields::summarize(d);
}

// A finished calibration, kept so that a rerun of the study (a resumed job) does not repeat it:
// effective/<case>_v<speed>.h5 (temporary name, then rename), keyed by the signatures of the
// calibration set's realizations and the fit's options. The run at the fitted values is made
// again on load (one run; its observables are not stored).
std::string calibration_signature(const std::vector<std::string>& realization_signatures,
                                  const EffectiveOptions& eo) {
  std::ostringstream s;
  s << "effective-1;";
  for (const auto& r : realization_signatures) s << r << ";";
  for (auto p : eo.calibration.fitted) s << to_string(p) << ",";
  const auto& c = eo.calibration;
  s << c.use_histories << c.use_wave_speed << c.use_bulk_front << c.use_damage << ";"
    << eo.calibration_fraction << ";" << c.max_iterations << ";" << c.finite_difference_step << ";"
    << c.history_floor_fraction << ";" << c.speed_floor << ";" << c.damage_floor;
  return std::to_string(fnv1a(s.str()));
}

void save_calibration(const std::string& path, const std::string& signature,
                      const CalibrationResult& f) {
  auto h = h5::File::create(path);
  h.attribute("/", "signature", signature);
  for (const auto& n : effective_parameter_names.entries)
    h.attribute("/", to_string(n.value), f.values.get(n.value));
  h.write("/standard_error", f.standard_error,
          {"as each fitted parameter", "standard error of each fitted parameter, in order"});
  h.write("/correlation", f.correlation, {"1", "correlation of the fitted parameters, row-major"});
  for (auto [name, v] :
       {std::pair{"chi2", f.chi2}, {"chi2_start", f.chi2_start}, {"seconds", f.seconds}})
    h.attribute("/", name, v);
  for (auto [name, v] : {std::pair{"residuals", f.residuals},
                         {"observations", f.observations},
                         {"iterations", f.iterations},
                         {"evaluations", f.evaluations}})
    h.attribute("/", name, double(v));
  h.attribute("/", "status", f.status);
  h.commit();
}

bool load_calibration(const std::string& path, const std::string& signature, CalibrationResult& f) {
  if (!std::filesystem::exists(path)) return false;
  try {
    const auto h = h5::File::open_read(path);
    if (h.string_attribute("/", "signature") != signature) return false;
    for (const auto& n : effective_parameter_names.entries)
      f.values.set(n.value, h.double_attribute("/", to_string(n.value)));
    f.standard_error = h.read_doubles("/standard_error");
    f.correlation = h.read_doubles("/correlation");
    f.chi2 = h.double_attribute("/", "chi2");
    f.chi2_start = h.double_attribute("/", "chi2_start");
    f.seconds = h.double_attribute("/", "seconds");
    f.residuals = std::size_t(h.double_attribute("/", "residuals"));
    f.observations = std::size_t(h.double_attribute("/", "observations"));
    f.iterations = std::size_t(h.double_attribute("/", "iterations"));
    f.evaluations = std::size_t(h.double_attribute("/", "evaluations"));
    f.status = h.string_attribute("/", "status") + " (kept from an earlier run)";
    return true;
  } catch (const std::exception&) {
    return false; // unreadable: calibrate again
  }
}

} // namespace

void StudyRun::effective() {
  const auto& eo = opt.effective;
  if (!eo.enabled || !opt.gathers()) return;
  std::map<std::string, std::string> signature_of;
  for (const auto& j : jobs) signature_of[j.file] = j.signature;
  std::size_t vc = 0;
  if (eo.calibration_speed != 0.)
    vc = std::size_t(std::find(opt.speeds.begin(), opt.speeds.end(), eo.calibration_speed) -
                     opt.speeds.begin());
  ImpactControl control;
  control.domain = ranks > 1 ? MPI_COMM_WORLD : MPI_COMM_NULL;
  // the finished realizations [r0, r1) of case c at speed v, and their mean wall time
  auto load_set = [&](std::size_t c, std::size_t v, std::size_t r0, std::size_t r1, double* seconds,
                      std::vector<std::string>* signatures = nullptr) {
    std::vector<Observables> out;
    double s = 0.;
    for (std::size_t r = r0; r < r1; ++r) {
      const std::string f = app.output(job_file(cases[c], opt.speeds[v], long(r))).string();
      if (!done(f, signature_of[f])) continue;
      if (signatures) signatures->push_back(signature_of[f]);
      const Loaded l = load(f);
      out.push_back(observables_of(l));
      s += l.seconds;
    }
    if (seconds) *seconds = out.empty() ? NAN : s / double(out.size());
    return out;
  };
  auto naive_of = [&](std::size_t c, std::size_t v, Observables& o, double* seconds) {
    const std::string f = app.output(job_file(cases[c], opt.speeds[v], -1)).string();
    if (!opt.naive || !done(f, signature_of[f])) return false;
    const Loaded l = load(f);
    o = observables_of(l);
    if (seconds) *seconds = l.seconds;
    return true;
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const StudyCase& sc = cases[c];
    if (!sc.heterogeneity.random() || !sc.runs_at(opt.speeds[vc])) continue;
    EffectiveCase ec;
    ec.c = c;
    ec.v = vc;
    const std::size_t n = n_of[c];
    const std::size_t ncal = std::size_t(std::floor(eo.calibration_fraction * double(n)));
    auto prepare = [this, c](const ImpactProblem& p) {
      return [this, c, target = p.target_body](System& s) {
        naive_samplers[c]->apply(s, target, opt.seed, 0);
      };
    };
    try {
      if (ncal < 2 || n - ncal < 2)
        throw InvalidParameter("effective_model/calibration_fraction",
                               format_double(eo.calibration_fraction),
                               "a split of study/realizations = " + std::to_string(n) +
                                   " into two sets of >= 2 realizations each");
      double s_cal = NAN, s_chk = NAN;
      std::vector<std::string> used;
      const auto cal = load_set(c, vc, 0, ncal, &s_cal, &used);
      const auto chk = load_set(c, vc, ncal, n, &s_chk);
      if (cal.size() < 2 || chk.size() < 2)
        throw std::runtime_error("fewer than 2 finished realizations in a set (" +
                                 std::to_string(cal.size()) + " and " + std::to_string(chk.size()) +
                                 ")");
      ec.realizations = cal.size() + chk.size();
      ec.seconds_per_realization =
          (s_cal * double(cal.size()) + s_chk * double(chk.size())) / double(ec.realizations);
      const ImpactProblem p = problem_for(sc, vc);
      const auto target = ensemble_target(cal);
      const std::string kept =
          app.output("effective/" + sc.name + "_" + speed_key(opt.speeds[vc]) + ".h5").string();
      const std::string sig = calibration_signature(used, eo);
      // rank 0 reads the kept file and tells the others (who need only the values)
      int is_kept = rank == 0 ? int(load_calibration(kept, sig, ec.fit)) : 0;
      if (ranks > 1) MPI_Bcast(&is_kept, 1, MPI_INT, 0, MPI_COMM_WORLD);
      if (is_kept) {
        double v[4] = {ec.fit.values.stiffness_scale, ec.fit.values.micromodulus_exponent,
                       ec.fit.values.critical_stretch_scale, ec.fit.values.yield_scale};
        if (ranks > 1) MPI_Bcast(v, 4, MPI_DOUBLE, 0, MPI_COMM_WORLD);
        ec.fit.values = {v[0], v[1], v[2], v[3]};
        // the fitted model's run is made again (its observables are not kept)
        ec.fit.best = run_effective(p, ec.fit.values, prepare(p), control);
        if (rank == 0)
          std::cerr << "[" << def.name << "] effective model: " << sc.name
                    << " kept from an earlier run (" << kept << ")" << std::endl;
      } else {
        if (rank == 0)
          std::cerr << "[" << def.name << "] effective model: " << sc.name << " at "
                    << opt.speeds[vc] << " m/s on " << cal.size() << " realizations" << std::endl;
        ec.fit = calibrate_effective_model(p, prepare(p), target, eo.calibration, control);
        if (rank == 0) {
          std::filesystem::create_directories(app.output("effective"));
          save_calibration(kept, sig, ec.fit);
        }
      }
      Observables naive;
      double naive_seconds = NAN;
      const bool has_naive = naive_of(c, vc, naive, &naive_seconds);
      ec.naive_seconds = naive_seconds;
      const Observables best = observables(ec.fit.best);
      for (int set = 0; set < 2; ++set) {
        EffectiveCheck k;
        k.v = vc;
        k.role = set == 0 ? "calibration set" : "check set";
        k.ensemble = set == 0 ? target : ensemble_target(chk);
        summarize_set(set == 0 ? cal : chk, k);
        k.n = k.ensemble.realizations;
        k.naive = naive;
        k.has_naive = has_naive;
        k.effective = best;
        k.effective_seconds = ec.fit.best.seconds;
        k.history_time = ec.fit.best.history_time;
        ec.checks.push_back(std::move(k));
      }
      ec.fit.best = ImpactResult{}; // its observables are kept above
      for (std::size_t v = 0; v < opt.speeds.size(); ++v) {
        if (v == vc || !sc.runs_at(opt.speeds[v])) continue;
        const auto all = load_set(c, v, 0, n, nullptr);
        if (all.size() < 2) continue;
        EffectiveCheck k;
        k.v = v;
        k.role = "other speed";
        k.ensemble = ensemble_target(all);
        summarize_set(all, k);
        k.n = all.size();
        k.has_naive = naive_of(c, v, k.naive, nullptr);
        const ImpactProblem pv = problem_for(sc, v);
        const ImpactResult r = run_effective(pv, ec.fit.values, prepare(pv), control);
        k.effective = observables(r);
        k.effective_seconds = r.seconds;
        k.history_time = r.history_time;
        ec.checks.push_back(std::move(k));
      }
    } catch (const std::exception& e) {
      ec.error = e.what();
      if (rank == 0)
        std::cerr << "[" << def.name << "] effective model: " << sc.name << ": " << ec.error
                  << std::endl;
    }
    effective_cases.push_back(std::move(ec));
  }
}

} // namespace periscale::workflows::detail
