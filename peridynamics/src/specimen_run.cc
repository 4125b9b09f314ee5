// run_specimen (specimen_run.h): a user-defined problem from set-up to the end time, with its
// probes, reactions and crack output, checkpointed like run_impact.
#include "periscale/peridynamics/specimen_run.h"

#include "periscale/core/errors.h"
#include "periscale/core/hdf5_io.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace periscale::peridynamics {

void SpecimenProblem::validate() const {
  options.validate();
  if (bodies.empty()) throw InvalidParameter("problem/bodies", "", "at least one body");
  require_in_range("solver/end_time", end_time, 0., 1., true);
  require_in_range("problem/history_samples", double(history_samples), 1., 1e6);
  require_in_range("solver/max_energy_growth", max_energy_growth, 0., 1e3, true);
  require_in_range("output/energy_interval", double(energy_interval), 1., 1e9);
  for (double t : field_times) require_in_range("output/times", t, 0., end_time);
  for (const auto& c : boundaries) c.validate("boundary: " + c.name);
  for (const auto& l : loads) l.validate("boundary: " + l.name);
  const auto nb = int(bodies.size());
  for (const auto& c : cracks) {
    const double nn = std::hypot(c.normal[0], c.normal[1], c.normal[2]);
    if (!(nn > 0) || !std::isfinite(nn))
      throw InvalidParameter("crack: " + c.name + "/normal", "0", "a nonzero finite vector");
    require_in_range("crack: " + c.name + "/thickness", c.thickness, 0., 1.);
    if (c.body < -1 || c.body >= nb)
      throw InvalidParameter("crack: " + c.name + "/body", std::to_string(c.body), "a body");
  }
  for (const auto& q : planes) {
    const double nn = std::hypot(q.normal[0], q.normal[1], q.normal[2]);
    if (!(nn > 0) || !std::isfinite(nn))
      throw InvalidParameter("probe: " + q.name + "/normal", "0", "a nonzero finite vector");
  }
}

namespace {

// Records the histories; every method is called on every rank alike (several are collective).
class SpecimenRecorder {
public:
  // samples: the history intervals, at most one per step
  SpecimenRecorder(System& sys, const SpecimenProblem& p, SpecimenResult& r, std::size_t samples)
      : sys_(sys), p_(p), r_(r), samples_(samples) {
    for (const auto& q : p.points) r.point_nodes.push_back(sys.nearest_node(q.point));
    for (auto i : r.point_nodes) point_ref_.push_back(sys.reference_position(i));
    const double h = sys.options().spacing;
    const auto own = sys.owned_nodes();
    plane_nodes_.resize(p.planes.size());
    for (std::size_t q = 0; q < p.planes.size(); ++q) {
      const auto& pl = p.planes[q];
      const double nn = std::hypot(pl.normal[0], pl.normal[1], pl.normal[2]);
      std::uint64_t count = 0;
      for (std::size_t i = own[0]; i < own[1]; ++i) {
        if (!sys.active(i) || (pl.body >= 0 && sys.body_of(i) != pl.body)) continue;
        const auto x = sys.reference_position(i);
        double s = 0.;
        for (int a = 0; a < 3; ++a) s += (x[a] - pl.point[a]) * pl.normal[a] / nn;
        // one layer: [-h/2, h/2) shifted by a round-off margin, so that a plane midway between
        // two layers takes one of them whichever way their positions rounded
        const double lo = -0.5 * h - 1e-9 * h, hi = 0.5 * h - 1e-9 * h;
        if (s >= lo && s < hi) plane_nodes_[q].push_back(i), ++count;
      }
      r.plane_nodes.push_back(std::size_t(sys.domain().sum(count)));
      if (r.plane_nodes.back() == 0)
        throw InvalidParameter("probe: " + pl.name + "/point", "a plane",
                               "a plane through the bodies", "no node lies within h/2 of it");
    }
    r.boundary_nodes = sys.boundary_node_counts();
    r.load_nodes = sys.load_node_counts();
    initial_broken_ = broken_flags();
  }

  void begin(bool resumed) {
    sys_.share_nodes(r_.point_nodes);
    next_history_ = r_.times.size();
    next_field_ = r_.field_times.size();
    if (resumed) return;
    r_.initial_energy = sys_.energies().total();
    record_history();
    next_history_ = 1;
    sample_energy();
    while (next_field_ < p_.field_times.size() && p_.field_times[next_field_] <= 0.5 * sys_.dt())
      record_field();
  }

  void record_step(std::size_t total, const ImpactObserver& obs) {
    const double dt = sys_.dt();
    while (next_history_ <= samples_ &&
           sys_.time() >= double(next_history_) * p_.end_time / double(samples_) - 0.5 * dt) {
      record_history();
      ++next_history_;
    }
    while (next_field_ < p_.field_times.size() &&
           sys_.time() >= p_.field_times[next_field_] - 0.5 * dt) {
      record_field();
      if (obs.field) obs.field(sys_, next_field_ - 1);
    }
    const std::size_t n = sys_.steps_done();
    if (n % p_.energy_interval == 0 || n == total) sample_energy();
  }

  std::size_t fields_done_at_start() const { return next_field_; }

  void save(h5::File& f) const {
    f.write("/specimen/times", r_.times, {"s", "time of each history sample"});
    f.write("/specimen/reactions", r_.reactions,
            {"N", "per sample, per boundary: reaction x, y, z (flattened)"});
    f.write("/specimen/boundary_displacement", r_.boundary_displacement,
            {"m", "per sample, per boundary: prescribed displacement x, y, z (flattened)"});
    f.write("/specimen/load_forces", r_.load_forces,
            {"N", "per sample, per load: total applied force x, y, z (flattened)"});
    f.write("/specimen/point_data", r_.point_data,
            {"m, m/s", "per sample, per point probe: u x, y, z, v x, y, z (flattened)"});
    f.write("/specimen/plane_velocity", r_.plane_velocity,
            {"m/s", "per sample, per plane probe: mean velocity x, y, z (flattened)"});
    f.write("/specimen/body_damage", r_.body_damage, {"1", "per sample, per body: mean damage"});
    f.write("/specimen/body_broken", r_.body_broken,
            {"1", "per sample, per body: broken half-bonds"});
    f.write("/specimen/energy_samples", r_.energy_samples,
            {"s, J, J, J, J, J, kg m/s, kg m/s, kg m/s",
             "per sample: time, kinetic, elastic, contact, total, boundary work, momentum"});
    f.write("/specimen/field_times", r_.field_times, {"s", "time of each crack snapshot"});
    std::vector<double> counts, flat;
    for (const auto& c : r_.crack_points) {
      counts.push_back(double(c.size() / 3));
      flat.insert(flat.end(), c.begin(), c.end());
    }
    f.write("/specimen/crack_counts", counts, {"1", "broken bonds at each crack snapshot"});
    f.write("/specimen/crack_points", flat, {"m", "their reference midpoints x, y, z"});
    f.attribute("/", "specimen_initial_energy_J", r_.initial_energy);
  }

  void load(const h5::File& f) {
    SpecimenResult l = r_; // a damaged file leaves the result as it was
    l.times = f.read_doubles("/specimen/times");
    l.reactions = f.read_doubles("/specimen/reactions");
    l.boundary_displacement = f.read_doubles("/specimen/boundary_displacement");
    l.load_forces = f.read_doubles("/specimen/load_forces");
    l.point_data = f.read_doubles("/specimen/point_data");
    l.plane_velocity = f.read_doubles("/specimen/plane_velocity");
    l.body_damage = f.read_doubles("/specimen/body_damage");
    l.body_broken = f.read_doubles("/specimen/body_broken");
    l.energy_samples = f.read_doubles("/specimen/energy_samples");
    l.field_times = f.read_doubles("/specimen/field_times");
    const auto counts = f.read_doubles("/specimen/crack_counts");
    const auto flat = f.read_doubles("/specimen/crack_points");
    l.crack_points.clear();
    std::size_t at = 0;
    for (double c : counts) {
      const std::size_t n = 3 * std::size_t(c);
      if (at + n > flat.size()) throw std::runtime_error("checkpoint: crack_points too short");
      l.crack_points.emplace_back(flat.begin() + long(at), flat.begin() + long(at + n));
      at += n;
    }
    l.initial_energy = f.double_attribute("/", "specimen_initial_energy_J");
    r_ = std::move(l);
  }

private:
  System& sys_;
  const SpecimenProblem& p_;
  SpecimenResult& r_;
  std::vector<std::array<double, 3>> point_ref_;
  std::vector<std::vector<std::size_t>> plane_nodes_; // this rank's own nodes of each plane
  std::vector<std::uint8_t> initial_broken_;          // own nodes' bonds broken at t = 0
  std::size_t samples_ = 1, next_history_ = 0, next_field_ = 0;

  // per own node and bond: whether it is broken (or cut) now; index (i - own_begin) * K + k
  std::vector<std::uint8_t> broken_flags() const {
    const auto own = sys_.owned_nodes();
    const std::size_t K = sys_.stencil_size();
    std::vector<std::uint8_t> f((own[1] - own[0]) * K, 0);
    for (std::size_t i = own[0]; i < own[1]; ++i)
      for (std::size_t k = 0; k < K; ++k) {
        const auto s = sys_.bond_state[sys_.bond_slot(i, k)];
        f[(i - own[0]) * K + k] = s == bond_broken || s == bond_cut;
      }
    return f;
  }

  void record_history() {
    const double t = sys_.time();
    r_.times.push_back(t);
    const auto R = sys_.boundary_reactions(); // collective
    for (std::size_t c = 0; c < R.size(); ++c) {
      const auto& cond = p_.boundaries[c];
      for (int a = 0; a < 3; ++a) {
        r_.reactions.push_back(R[c][std::size_t(a)]);
        r_.boundary_displacement.push_back(
            cond.constrained[std::size_t(a)] ? cond.displacement(a, t) : NAN);
      }
    }
    for (std::size_t l = 0; l < p_.loads.size(); ++l)
      for (int a = 0; a < 3; ++a)
        r_.load_forces.push_back(double(r_.load_nodes[l]) *
                                 p_.loads[l].node_force(a, t, sys_.options().spacing));
    for (std::size_t q = 0; q < r_.point_nodes.size(); ++q) {
      const auto x = sys_.position(r_.point_nodes[q]), v = sys_.velocity(r_.point_nodes[q]);
      for (int a = 0; a < 3; ++a) r_.point_data.push_back(x[a] - point_ref_[q][a]);
      for (int a = 0; a < 3; ++a) r_.point_data.push_back(v[a]);
    }
    for (const auto& nodes : plane_nodes_) { // mass-weighted means, summed in node order
      double acc[4] = {0., 0., 0., 0.};
      sys_.sum_along_ranks(acc, 4, [&](double* s) {
        for (auto i : nodes) {
          const double m = sys_.node_mass(i);
          const auto v = sys_.velocity(i);
          s[0] += m * v[0], s[1] += m * v[1], s[2] += m * v[2], s[3] += m;
        }
      });
      for (int a = 0; a < 3; ++a) r_.plane_velocity.push_back(acc[a] / acc[3]);
    }
    const std::size_t nb = sys_.bodies().size();
    const auto d = sys_.owned_damage();
    const auto own = sys_.owned_nodes();
    const std::size_t K = sys_.stencil_size();
    std::vector<double> acc(2 * nb, 0.);
    sys_.sum_along_ranks(acc.data(), int(acc.size()), [&](double* s) {
      for (std::size_t i = own[0]; i < own[1]; ++i) {
        if (!sys_.active(i)) continue;
        const std::size_t b = std::size_t(sys_.body_of(i));
        s[b] += d[i - own[0]];
        for (std::size_t k = 0; k < K; ++k)
          if (sys_.bond_state[sys_.bond_slot(i, k)] == bond_broken) s[nb + b] += 1.;
      }
    });
    for (std::size_t b = 0; b < nb; ++b) {
      r_.body_damage.push_back(acc[b] / double(body_nodes(b)));
      r_.body_broken.push_back(acc[nb + b]);
    }
  }

  std::size_t body_nodes(std::size_t b) {
    if (body_nodes_.empty()) {
      const std::size_t nb = sys_.bodies().size();
      body_nodes_.assign(nb, 0);
      for (std::size_t i = 0; i < sys_.size(); ++i)
        if (sys_.active(i)) ++body_nodes_[std::size_t(sys_.body_of(i))];
    }
    return std::max<std::size_t>(1, body_nodes_[b]);
  }
  std::vector<std::size_t> body_nodes_;

  void sample_energy() { // collective
    const auto E = sys_.energies();
    const auto P = sys_.momentum();
    r_.energy_samples.insert(r_.energy_samples.end(),
                             {sys_.time(), E.kinetic, E.elastic, E.contact, E.total(),
                              E.boundary_work, P[0], P[1], P[2]});
    const double scale = std::max({r_.initial_energy, std::abs(E.boundary_work), 1e-300});
    const double excess = E.total() - r_.initial_energy - E.boundary_work;
    if (excess > p_.max_energy_growth * scale) {
      std::ostringstream os;
      os << "unstable run: total energy exceeds the initial energy plus the boundary work by "
         << 100. * excess / scale
         << " % (limit solver/max_energy_growth = " << 100. * p_.max_energy_growth << " %) at step "
         << sys_.steps_done() << " (t = " << sys_.time() << " s) with dt = " << sys_.dt()
         << " s. Reduce solver/safety_factor (now " << p_.options.safety_factor << ").";
      throw std::runtime_error(os.str());
    }
  }

  // the reference midpoints of the bonds broken since t = 0 (each bond once: from its lower
  // node), gathered in node order on every rank
  void record_field() {
    r_.field_times.push_back(sys_.time());
    const auto own = sys_.owned_nodes();
    const std::size_t K = sys_.stencil_size();
    std::vector<double> mine;
    for (std::size_t i = own[0]; i < own[1]; ++i)
      for (std::size_t k = 0; k < K; ++k) {
        const auto s = sys_.bond_state[sys_.bond_slot(i, k)];
        if ((s != bond_broken && s != bond_cut) || initial_broken_[(i - own[0]) * K + k]) continue;
        const std::size_t j = sys_.lattice().neighbour(i, k);
        if (j < i) continue;
        const auto a = sys_.reference_position(i), b = sys_.reference_position(j);
        for (int c = 0; c < 3; ++c) mine.push_back(0.5 * (a[c] + b[c]));
      }
    r_.crack_points.push_back(sys_.domain().all_gather(mine));
    ++next_field_;
  }
};

} // namespace

SpecimenResult run_specimen(const SpecimenProblem& p, const std::function<void(System&)>& prepare,
                            const ImpactObserver& obs, const ImpactControl& ctl) {
  p.validate();
  const auto t0 = std::chrono::steady_clock::now();
  System sys(p.bodies, p.options);
  if (prepare) prepare(sys);
  for (const auto& c : p.cracks) {
    const Shape* extent = c.extent ? &*c.extent : nullptr;
    if (sys.break_bonds_through_slab(c.point, c.normal, c.thickness, c.body,
                                     c.closed ? bond_cut : bond_broken, extent) == 0)
      throw InvalidParameter("crack: " + c.name + "/point", "a crack",
                             "a crack through a body's bonds", "it separates no bond");
  }
  for (const auto& b : p.boundaries) sys.add_boundary(b);
  for (const auto& l : p.loads) sys.add_load(l);
  if (ctl.domain != MPI_COMM_NULL) sys.distribute(ctl.domain);
  sys.finalize();
  const std::size_t total = fit_steps_to_end_time(sys, p.end_time);

  SpecimenResult r;
  SpecimenRecorder rec(sys, p, r, std::min(p.history_samples, total));
  const bool use_ckpt = !ctl.checkpoint_path.empty();
  if (use_ckpt)
    r.resumed = sys.read_checkpoint(ctl.checkpoint_path, ctl.signature, [&](const h5::File& f) {
      rec.load(f);
      if (ctl.load_extra) ctl.load_extra(f);
    });
  rec.begin(r.resumed);
  if (obs.start) obs.start(sys, r.resumed);
  if (!r.resumed && obs.field)
    for (std::size_t k = 0; k < rec.fields_done_at_start(); ++k) obs.field(sys, k);
  std::vector<std::size_t> shared = r.point_nodes;
  if (obs.step_nodes)
    for (auto i : obs.step_nodes(sys)) shared.push_back(i);
  const auto t_run = std::chrono::steady_clock::now();
  while (sys.steps_done() < total) {
    sys.step();
    sys.share_nodes(shared);
    rec.record_step(total, obs);
    if (obs.step) obs.step(sys);
    const std::size_t n = sys.steps_done();
    if (use_ckpt && ctl.checkpoint_interval && n % ctl.checkpoint_interval == 0 && n < total)
      sys.write_checkpoint(ctl.checkpoint_path, ctl.signature, [&](h5::File& f) {
        rec.save(f);
        if (ctl.save_extra) ctl.save_extra(f);
      });
  }
  r.seconds_stepping =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_run).count();
  if (obs.finish) obs.finish(sys);
  const auto E = sys.energies();
  const double scale = std::max({r.initial_energy, std::abs(E.boundary_work), 1e-300});
  r.unaccounted_energy = (E.total() - r.initial_energy - E.boundary_work) / scale;
  r.steps = sys.steps_done();
  r.nodes = 0;
  for (std::size_t i = 0; i < sys.size(); ++i) r.nodes += sys.active(i);
  r.half_bonds = sys.half_bonds();
  r.dt = sys.dt();
  r.stable_dt = sys.stable_time_step();
  r.state_hash = sys.state_hash();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

} // namespace periscale::peridynamics
