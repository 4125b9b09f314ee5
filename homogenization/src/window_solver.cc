// Window boundary-value problems on deal.II (step-8 style elasticity, step-3 style scalar),
// specialised to pixel-aligned Q1 meshes: every cell has the same shape, so the strain-
// displacement matrices B at the quadrature points are computed once, and each cell's stiffness
// is a table lookup by material (phase, grain).
#include "periscale/homogenization/apparent.h"
#include "periscale/homogenization/bounds.h"

#include "periscale/core/errors.h"

#include <deal.II/base/function.h>
#include <deal.II/base/index_set.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparse_direct.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>
#include <deal.II/lac/vector.h>
#include <deal.II/numerics/vector_tools.h>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Epetra_MultiVector.h>
#include <Teuchos_ParameterList.hpp>
#include <Teuchos_TimeMonitor.hpp>
#include <p4est_base.h>
#include <sc.h>

#include <mpi.h>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <type_traits>

namespace periscale::homogenization {

namespace {
// See WindowSolver::initialize_amg: ML's set-up and tear-down are not thread-safe.
std::mutex& ml_mutex() {
  static std::mutex m;
  return m;
}
// Building Trilinos objects calls collectives (an Epetra map's constructor calls
// MPI_Allreduce), and MPI forbids concurrent collectives on one communicator even under
// MPI_THREAD_MULTIPLE. So each serial window solve on a thread borrows a duplicate of
// MPI_COMM_SELF of its own: duplicates are made under comm_self_mutex() (MPI_Comm_dup is itself
// a collective), returned to the pool after the solve and reused; MPI_Finalize frees them.
// deal.II's default-constructed Trilinos objects share one global Epetra communicator on
// MPI_COMM_SELF, so those are built under the same lock, and only where needed. Guarded by
// BoundFieldsOnThreads.EqualOneThreadBitForBit and
// Homogenization.ThreadedAmgSetupIsSafeAndAgreesWithOneThreadWithinTolerance.
std::mutex& comm_self_mutex() {
  static std::mutex m;
  return m;
}
class SelfCommunicator {
public:
  SelfCommunicator() {
    int init = 0, fin = 0;
    MPI_Initialized(&init);
    MPI_Finalized(&fin);
    if (!init || fin) return; // no MPI: nothing to collide (Trilinos's serial stub)
    std::lock_guard<std::mutex> lock(comm_self_mutex());
    auto& free = pool();
    if (free.empty()) {
      MPI_Comm_dup(MPI_COMM_SELF, &comm_);
    } else {
      comm_ = free.back();
      free.pop_back();
    }
  }
  ~SelfCommunicator() {
    if (comm_ == MPI_COMM_SELF) return;
    std::lock_guard<std::mutex> lock(comm_self_mutex());
    pool().push_back(comm_);
  }
  SelfCommunicator(const SelfCommunicator&) = delete;
  SelfCommunicator& operator=(const SelfCommunicator&) = delete;
  MPI_Comm get() const { return comm_; }

private:
  static std::vector<MPI_Comm>& pool() {
    static std::vector<MPI_Comm> p;
    return p;
  }
  MPI_Comm comm_ = MPI_COMM_SELF;
};

// A PreconditionAMG built under comm_self_mutex() (deal.II's default Trilinos objects live on
// MPI_COMM_SELF, see SelfCommunicator) whose ML hierarchy is destroyed under ml_mutex().
struct SerializedAMG {
  std::unique_ptr<dealii::TrilinosWrappers::PreconditionAMG> holder = [] {
    std::lock_guard<std::mutex> lock(comm_self_mutex());
    return std::make_unique<dealii::TrilinosWrappers::PreconditionAMG>();
  }();
  dealii::TrilinosWrappers::PreconditionAMG& amg = *holder;
  SerializedAMG() = default;
  SerializedAMG(const SerializedAMG&) = delete;
  SerializedAMG& operator=(const SerializedAMG&) = delete;
  ~SerializedAMG() {
    std::lock_guard<std::mutex> lock(ml_mutex());
    amg.clear();
  }
};
} // namespace

int voigt_size(Physics p, int dim) {
  return p == Physics::scalar ? dim : (dim == 2 ? 3 : 6);
}
const ApparentTensor& WindowResult::get(BoundaryCondition bc) const {
  for (const auto& t : tensors)
    if (t.bc == bc) return t;
  throw std::logic_error("boundary condition not solved: " + to_string(bc));
}

namespace {

// Voigt index -> tensor index pair (engineering shear): 2D (11, 22, 12); 3D (11, 22, 33, 23, 13,
// 12)
std::pair<int, int> voigt_pair(int v, int dim) {
  static const int p2[3][2] = {{0, 0}, {1, 1}, {0, 1}};
  static const int p3[6][2] = {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}};
  return dim == 2 ? std::pair{p2[v][0], p2[v][1]} : std::pair{p3[v][0], p3[v][1]};
}

// Cubic crystal rotated by Euler angles (ZXZ), as a 6x6 Voigt matrix (3D index order).
std::vector<double> rotated_cubic(const Phase& ph, const std::array<double, 3>& e) {
  const double c1 = std::cos(e[0]), s1 = std::sin(e[0]), c = std::cos(e[1]), s = std::sin(e[1]),
               c2 = std::cos(e[2]), s2 = std::sin(e[2]);
  const double R[3][3] = {{c1 * c2 - s1 * s2 * c, -c1 * s2 - s1 * c2 * c, s1 * s},
                          {s1 * c2 + c1 * s2 * c, -s1 * s2 + c1 * c2 * c, -c1 * s},
                          {s2 * s, c2 * s, c}};
  auto C0 = [&](int i, int j, int k, int l) {
    if (i == j && k == l) return i == k ? ph.c11 : ph.c12;
    if ((i == k && j == l) || (i == l && j == k)) return ph.c44;
    return 0.;
  };
  std::vector<double> V(36, 0.);
  for (int v = 0; v < 6; ++v)
    for (int w = 0; w < 6; ++w) {
      const auto [i, j] = voigt_pair(v, 3);
      const auto [k, l] = voigt_pair(w, 3);
      double sum = 0.;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          for (int cc = 0; cc < 3; ++cc)
            for (int d = 0; d < 3; ++d) {
              const double t = C0(a, b, cc, d);
              if (t != 0.) sum += R[i][a] * R[j][b] * R[k][cc] * R[l][d] * t;
            }
      V[std::size_t(v * 6 + w)] = sum;
    }
  return V;
}

} // namespace

std::vector<double> local_stiffness(const Microstructure& m, std::size_t pixel, Physics p) {
  const Phase& ph = m.phases.at(std::size_t(m.phase.at(pixel)));
  const int dim = m.dim, nv = voigt_size(p, dim);
  std::vector<double> D(std::size_t(nv * nv), 0.);
  if (p == Physics::scalar) {
    for (int i = 0; i < nv; ++i) D[std::size_t(i * nv + i)] = ph.conductivity;
    return D;
  }
  std::vector<double> D3(36, 0.);
  if (ph.cubic) {
    const std::array<double, 3> e = m.grain.empty() || m.orientation.empty()
                                        ? std::array<double, 3>{0., 0., 0.}
                                        : m.orientation.at(std::size_t(m.grain.at(pixel)));
    D3 = rotated_cubic(ph, e);
  } else {
    const double G = ph.shear_modulus, lambda = ph.bulk_modulus - 2. * G / 3.;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) D3[std::size_t(i * 6 + j)] = lambda + (i == j ? 2 * G : 0.);
    for (int i = 3; i < 6; ++i) D3[std::size_t(i * 6 + i)] = G;
  }
  if (dim == 3) return D3;
  const int keep[3] = {0, 1, 5}; // plane strain: 11, 22, 12
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) D[std::size_t(a * 3 + b)] = D3[std::size_t(keep[a] * 6 + keep[b])];
  return D;
}

bool mpi_allows_threads() {
  int init = 0;
  MPI_Initialized(&init);
  if (!init) return true;
  int level = MPI_THREAD_SINGLE;
  MPI_Query_thread(&level);
  return level == MPI_THREAD_MULTIPLE;
}

namespace {

using namespace dealii;

template <int dim> class WindowSolver {
public:
  // distributed: a parallel::distributed::Triangulation over comm (p4est), Trilinos matrices and
  // vectors, CG + AMG; otherwise a serial triangulation (UMFPACK or CG + AMG).
  WindowSolver(const Microstructure& m, const WindowOptions& o, MPI_Comm comm, bool distributed)
      : n_(m.n), o_(o), comm_(comm), distributed_(distributed),
        ncomp_(o.physics == Physics::scalar ? 1 : dim), nv_(voigt_size(o.physics, dim)),
        tria_(distributed ? std::make_unique<parallel::distributed::Triangulation<dim>>(comm)
                          : std::make_unique<Triangulation<dim>>()),
        fe_(FE_Q<dim>(1), unsigned(ncomp_)), dof_(*tria_) {
    std::vector<unsigned> rep(dim);
    Point<dim> lo, hi;
    for (int a = 0; a < dim; ++a) {
      rep[a] = unsigned(m.n[a] * std::size_t(o.elements_per_pixel));
      hi[a] = double(m.n[a]); // unit pixels: apparent tensors do not depend on the scale
      volume_ *= hi[a];
    }
    // p4est partitions coarse cells (trees): keep their number small by refining a coarser
    // mesh globally as long as every edge count stays divisible (the cells stay pixel-aligned)
    unsigned levels = 0;
    if (distributed)
      for (;;) {
        bool even = true;
        for (int a = 0; a < dim; ++a) even = even && rep[a] % 2 == 0 && rep[a] > 2;
        if (!even || levels == 6) break;
        for (int a = 0; a < dim; ++a) rep[a] /= 2;
        ++levels;
      }
    GridGenerator::subdivided_hyper_rectangle(*tria_, rep, lo, hi, true); // ids 2a, 2a+1
    if (levels) tria_->refine_global(levels);
    dof_.distribute_dofs(fe_);
    owned_ = dof_.locally_owned_dofs();
    DoFTools::extract_locally_relevant_dofs(dof_, relevant_);
    // the pixel under every cell (fixed for the mesh; materials change per window)
    for (const auto& cell : tria_->active_cell_iterators()) {
      if (cell->is_artificial()) continue;
      const auto c = cell->center();
      std::array<std::size_t, 3> ix{0, 0, 0};
      for (int a = 0; a < dim; ++a) ix[a] = std::min(n_[a] - 1, std::size_t(std::floor(c[a])));
      cell->set_user_index(unsigned(cell_pixel_.size()));
      cell_pixel_.push_back((ix[0] * n_[1] + ix[1]) * n_[2] + ix[2]);
    }
    cell_material_.assign(cell_pixel_.size(), 0);
    // B matrices at the quadrature points (identical for every cell of the uniform mesh),
    // from one cell of the mesh's size: a distributed mesh's first active cell may be an
    // artificial, unrefined one
    QGauss<dim> quad(2);
    FEValues<dim> fv(fe_, quad, update_gradients | update_JxW_values);
    Triangulation<dim> one_cell;
    GridGenerator::hyper_cube(one_cell, 0., 1. / double(o.elements_per_pixel));
    fv.reinit(one_cell.begin_active());
    nq_ = quad.size();
    dpc_ = fe_.n_dofs_per_cell();
    B_.assign(nq_ * dpc_ * std::size_t(nv_), 0.);
    for (unsigned q = 0; q < nq_; ++q) {
      JxW_.push_back(fv.JxW(q));
      for (unsigned i = 0; i < dpc_; ++i) {
        const int c = int(fe_.system_to_component_index(i).first);
        const Tensor<1, dim> g = fv.shape_grad_component(i, q, unsigned(c));
        for (int v = 0; v < nv_; ++v) {
          double b = 0.;
          if (o.physics == Physics::scalar)
            b = g[v];
          else {
            const auto [a, bb] = voigt_pair(v, dim);
            if (a == bb)
              b = c == a ? g[a] : 0.;
            else
              b = (c == a ? g[bb] : 0.) + (c == bb ? g[a] : 0.);
          }
          B_[(q * dpc_ + i) * std::size_t(nv_) + std::size_t(v)] = b;
        }
      }
    }
    // our constraints only fix dofs to zero (no couplings), so the plain pattern serves all
    if (distributed) {
      dsparsity_ = std::make_unique<DynamicSparsityPattern>(relevant_); // (not copyable)
      DoFTools::make_sparsity_pattern(dof_, *dsparsity_);
      SparsityTools::distribute_sparsity_pattern(*dsparsity_, owned_, comm_, relevant_);
    } else {
      DynamicSparsityPattern dsp(dof_.n_dofs());
      DoFTools::make_sparsity_pattern(dof_, dsp);
      sparsity_.copy_from(dsp);
    }
  }

  // The window's materials: per distinct (phase, grain) its stiffness D and element matrix
  // (the mesh, DoFs, sparsity and constraints stay: windows of one shape share them).
  void set_materials(const Microstructure& m) {
    if (m.dim != dim || m.n != n_)
      throw std::logic_error("WindowSolver: a window of another shape than the mesh");
    D_.clear();
    Ke_.clear();
    std::map<std::pair<int, int>, int> key;
    for (std::size_t c = 0; c < cell_pixel_.size(); ++c) {
      const std::size_t px = cell_pixel_[c];
      const int ph = m.phase[px];
      const bool cubic = m.phases[std::size_t(ph)].cubic && o_.physics == Physics::elasticity;
      const std::pair<int, int> k{ph, cubic && !m.grain.empty() ? m.grain[px] : -1};
      auto it = key.find(k);
      if (it == key.end()) {
        it = key.emplace(k, int(D_.size())).first;
        D_.push_back(local_stiffness(m, px, o_.physics));
      }
      cell_material_[c] = it->second;
    }
    // element matrices per material
    for (const auto& D : D_) {
      FullMatrix<double> K(dpc_, dpc_);
      for (unsigned q = 0; q < nq_; ++q)
        for (unsigned i = 0; i < dpc_; ++i) {
          std::vector<double> DB(std::size_t(nv_), 0.); // D B_i
          for (int a = 0; a < nv_; ++a)
            for (int b = 0; b < nv_; ++b) DB[a] += D[std::size_t(a * nv_ + b)] * Bq(q, i, b);
          for (unsigned j = 0; j < dpc_; ++j) {
            double s = 0.;
            for (int a = 0; a < nv_; ++a) s += Bq(q, j, a) * DB[a];
            K(j, i) += s * JxW_[q];
          }
        }
      Ke_.push_back(K);
    }
  }
  // Constraints of every load-case pattern of these BCs, built once per mesh (before any
  // concurrent solve: solve() only reads them).
  void prepare(const std::vector<BoundaryCondition>& bcs) {
    for (BoundaryCondition bc : bcs)
      for (int k = 0; k < nv_; ++k) {
        const std::pair<int, int> key{int(bc), pattern(bc, k)};
        if (constraints_.count(key)) continue;
        auto& cons = constraints_[key];
        cons.reinit(relevant_);
        make_constraints(bc, k, cons);
        cons.close();
        if (!dense_ || distributed_) continue;
        auto& red = reduced_[key]; // the free dofs of this pattern (solve_dense)
        red.index.assign(dofs(), -1);
        for (std::size_t i = 0; i < dofs(); ++i)
          if (!cons.is_constrained(i)) red.index[i] = red.n++;
      }
    if (dense_ && !distributed_ && cell_dofs_.empty()) {
      std::vector<types::global_dof_index> idx(dpc_);
      for (const auto& cell : dof_.active_cell_iterators()) {
        cell->get_dof_indices(idx);
        cell_dofs_.insert(cell_dofs_.end(), idx.begin(), idx.end());
      }
    }
  }

  // Windows with at most dense_max_free unconstrained dofs are solved by a dense Cholesky of
  // the reduced (free-dof) matrix instead of UMFPACK: for the pipeline's small 3D windows
  // (4^3 voxels: 375 dofs) the sparse factorization's overhead dominated the window time.
  void use_dense_direct(bool on) { dense_ = on; }
  std::size_t dofs() const { return dof_.n_dofs(); }
  std::size_t cells() const { return tria_->n_global_active_cells(); }

  ApparentTensor solve(BoundaryCondition bc) {
    const auto t0 = std::chrono::steady_clock::now();
    ApparentTensor r;
    r.bc = bc;
    r.nv = nv_;
    r.mean_stress.assign(std::size_t(nv_ * nv_), 0.);
    r.mean_strain.assign(std::size_t(nv_ * nv_), 0.);
    r.energy.assign(std::size_t(nv_), 0.);
    r.hill_mandel.assign(std::size_t(nv_), 0.);
    r.iterations.assign(std::size_t(nv_), 0);
    // load cases grouped by their constraint pattern (one matrix set-up per pattern)
    std::map<int, std::vector<int>> groups;
    for (int k = 0; k < nv_; ++k) groups[pattern(bc, k)].push_back(k);
    for (const auto& [pat, loads] : groups) {
      const auto& cons = constraints_.at({int(bc), pat});
      if (distributed_)
        solve_distributed(bc, loads, cons, r);
      else if (dense_ && direct_solve())
        solve_dense(bc, pat, loads, cons, r);
      else
        solve_serial(bc, loads, cons, r);
    }
    // apparent tensor over the load cases (see apparent.h): d, t: M = <sigma> <eps>^-1; dt:
    // M = <sigma> eps0^-1 = <sigma> (unit eps0 per load case), whose diagonal is each load
    // case's energy <sigma . eps> by the mixed Hill-Mandel identity. C = sym(M).
    std::vector<double> M(std::size_t(nv_ * nv_), 0.);
    if (bc == BoundaryCondition::dt)
      M = r.mean_stress;
    else {
      const auto Einv = invert(r.mean_strain, nv_);
      for (int i = 0; i < nv_; ++i)
        for (int j = 0; j < nv_; ++j)
          for (int k = 0; k < nv_; ++k)
            M[std::size_t(i * nv_ + j)] +=
                r.mean_stress[std::size_t(i * nv_ + k)] * Einv[std::size_t(k * nv_ + j)];
    }
    r.C = symmetric_part(M, nv_, &r.asymmetry);
    r.S = invert(r.C, nv_);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }

private:
  std::array<std::size_t, 3> n_; // pixels per axis (unit pixels)
  WindowOptions o_;
  MPI_Comm comm_;
  bool distributed_;
  bool dense_ = false; // WindowFamily: small direct windows by dense Cholesky (solve_dense)
  int ncomp_, nv_;
  std::unique_ptr<Triangulation<dim>> tria_;
  FESystem<dim> fe_;
  DoFHandler<dim> dof_;
  IndexSet owned_, relevant_;
  double volume_ = 1.;
  std::vector<std::vector<double>> D_;
  std::vector<FullMatrix<double>> Ke_;
  std::vector<double> B_, JxW_;
  std::vector<std::size_t> cell_pixel_; // per active non-artificial cell (its user index)
  std::vector<int> cell_material_;      // per such cell: index into D_, Ke_
  std::map<std::pair<int, int>, AffineConstraints<double>> constraints_; // (bc, pattern)
  struct Reduced {
    std::vector<int> index; // global dof -> free index, or -1 if constrained
    int n = 0;
  };
  std::map<std::pair<int, int>, Reduced> reduced_; // (bc, pattern)
  std::vector<types::global_dof_index> cell_dofs_; // dpc_ per cell, in cell order
  unsigned nq_ = 0, dpc_ = 0;
  SparsityPattern sparsity_;                          // serial
  std::unique_ptr<DynamicSparsityPattern> dsparsity_; // distributed: locally relevant rows

  double Bq(unsigned q, unsigned i, int v) const {
    return B_[(q * dpc_ + i) * std::size_t(nv_) + std::size_t(v)];
  }

  TrilinosWrappers::PreconditionAMG::AdditionalData amg_data() const {
    TrilinosWrappers::PreconditionAMG::AdditionalData data;
    data.elliptic = true;
    data.higher_order_elements = false;
    data.smoother_sweeps = 2;
    data.aggregation_threshold = 1e-4; // 0.02 made more, smaller aggregates: 3D elastic t
                                       // 28 vs 22 CG its, 883 vs 681 MB at 32^3
    DoFTools::extract_constant_modes(dof_, ComponentMask(unsigned(ncomp_), true),
                                     data.constant_modes);
    return data;
  }

  int n_rigid_modes() const { return o_.physics == Physics::scalar ? 1 : (dim == 2 ? 3 : 6); }
  // Value of rigid-body mode j (translations, then rotations about the window centre: 2D
  // (-y, x); 3D about z (-y, x, 0), x (0, -z, y), y (z, 0, -x)) for component comp at offset x.
  static double rigid_mode(int j, int comp, const Tensor<1, dim>& x) {
    if (j < dim) return j == comp ? 1. : 0.;
    if (dim == 2) return comp == 0 ? -x[1] : x[0];
    const double r[3][3] = {{-x[1], x[0], 0.}, {0., -x[dim - 1], x[1]}, {x[dim - 1], 0., -x[0]}};
    return r[j - dim][comp];
  }
  // f(global dof, component, position - centre) once or more per locally owned, unconstrained dof
  template <class F> void for_free_owned_dofs(const AffineConstraints<double>& cons, F f) const {
    Point<dim> centre;
    for (int a = 0; a < dim; ++a) centre[a] = 0.5 * double(n_[a]);
    std::vector<types::global_dof_index> idx(dpc_);
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      cell->get_dof_indices(idx);
      for (unsigned i = 0; i < dpc_; ++i) {
        if (!owned_.is_element(idx[i]) || cons.is_constrained(idx[i])) continue;
        const auto [comp, vertex] = fe_.system_to_component_index(i);
        f(idx[i], int(comp), Tensor<1, dim>(cell->vertex(vertex) - centre));
      }
    }
  }

  // AMG with the full near-null space: translations and, in elasticity, the infinitesimal
  // rotations (3 in 2D, 6 modes in 3D). deal.II 9.4 has no rigid-body-mode extraction, so the
  // modes are built from the vertex positions and handed to ML directly.
  // ML 13.2 keeps the coarse-grid "QR fix" data in a file-scope global (ml_qr_fix.cpp:
  // `static ML_qr_fix* QRFixStructure`), written by ML_qr_fix_Create during the set-up and
  // freed by ML_qr_fix_Destroy when a hierarchy is destroyed. Two threads setting up or
  // destroying ML hierarchies at once crash in ML_qr_fix_Create (about 2 runs in 70 of
  // `OMP_NUM_THREADS=3 bench_homogenization 256 8 scalar 2`). Every ML set-up and every ML
  // destruction in this process therefore holds ml_mutex(); the solves (V-cycles) run
  // concurrently.
  void initialize_amg(TrilinosWrappers::PreconditionAMG& amg,
                      const TrilinosWrappers::SparseMatrix& A,
                      const AffineConstraints<double>& cons) const {
    std::lock_guard<std::mutex> lock(ml_mutex());
    const auto data = amg_data();
    Teuchos::ParameterList list;
    std::unique_ptr<Epetra_MultiVector> translations;
    data.set_parameters(list, translations, A);
    if (o_.physics == Physics::scalar || !o_.amg_rotations) {
      amg.initialize(A, list);
      return;
    }
    const Epetra_Map& map = A.trilinos_matrix().RowMap();
    const int nmodes = n_rigid_modes();
    Epetra_MultiVector modes(map, nmodes, true);
    for_free_owned_dofs(cons, [&](types::global_dof_index g, int comp, const Tensor<1, dim>& x) {
      const int lid = map.LID(static_cast<int>(g));
      for (int j = 0; j < nmodes; ++j) modes[j][lid] = rigid_mode(j, comp, x);
    });
    list.set("null space: type", "pre-computed");
    list.set("null space: dimension", nmodes);
    list.set("null space: vectors", modes.Values());
    amg.initialize(A, list);
  }

  // UMFPACK (serial windows only): asked for, or automatic and small enough
  bool direct_solve() const {
    return !distributed_ &&
           (o_.solver == LinearSolver::direct ||
            (o_.solver == LinearSolver::automatic && dofs() <= o_.direct_max_dofs));
  }
  // Traction BC, optional (WindowOptions::floating_traction): no pin. The floating (singular)
  // stiffness A is solved as A + eps (Q Q^T - I) applied to the matrix held as A + eps I, with Q
  // an orthonormal basis of the rigid-body modes: on the complement of the modes this is A, on
  // the modes eps, so the operator is SPD and its solution is the rigid-mode-free solution of
  // A w = b exactly (b is self-equilibrated, Q^T b = 0); the AMG of A + eps I preconditions it.
  // eps = 1e-3 x the largest element diagonal (1e-4 left the AMG coarse levels nearly
  // singular). Measured at 32^3, contrast 10, with rotations in the AMG near-null space: 22 CG
  // iterations floating vs 21 pinned, so the pin stays the default; with translations only the
  // pin needed 77 (aggregation threshold 0.02).
  bool floating(BoundaryCondition bc) const {
    const bool direct = direct_solve();
    // scalar problems keep the pin: their one near-null mode (constants) is handled well by
    // AMG, and the shift, fixed relative to the diagonal, would exceed the lowest eigenvalue of
    // large 2D windows (512^2: 50 CG iterations floating vs 12 pinned)
    return bc == BoundaryCondition::t && !direct && o_.floating_traction &&
           o_.physics == Physics::elasticity;
  }
  double floating_shift() const {
    double d = 0.;
    for (const auto& K : Ke_)
      for (unsigned i = 0; i < dpc_; ++i) d = std::max(d, K(i, i));
    if (distributed_) MPI_Allreduce(MPI_IN_PLACE, &d, 1, MPI_DOUBLE, MPI_MAX, comm_);
    return 1e-3 * d;
  }
  template <class VectorType>
  std::vector<VectorType> orthonormal_rigid_modes(const VectorType& like) const {
    AffineConstraints<double> none;
    std::vector<VectorType> Q(std::size_t(n_rigid_modes()), like);
    for (auto& q : Q) q = 0.;
    for_free_owned_dofs(none, [&](types::global_dof_index g, int comp, const Tensor<1, dim>& x) {
      for (std::size_t j = 0; j < Q.size(); ++j) Q[j](g) = rigid_mode(int(j), comp, x);
    });
    for (std::size_t j = 0; j < Q.size(); ++j) { // Gram-Schmidt, twice for round-off
      if constexpr (!std::is_same_v<VectorType, Vector<double>>)
        Q[j].compress(VectorOperation::insert);
      for (int pass = 0; pass < 2; ++pass)
        for (std::size_t i = 0; i < j; ++i) Q[j].add(-(Q[i] * Q[j]), Q[i]);
      Q[j] /= Q[j].l2_norm();
    }
    return Q;
  }
  template <class VectorType> struct FloatingOperator {
    const TrilinosWrappers::SparseMatrix& A; // holds A + eps I
    double eps;
    const std::vector<VectorType>& Q;
    void vmult(VectorType& dst, const VectorType& src) const {
      A.vmult(dst, src);
      dst.add(-eps, src);
      for (const auto& q : Q) dst.add(eps * (q * src), q);
    }
  };
  template <class VectorType>
  void solve_iterative(BoundaryCondition bc, int k, const TrilinosWrappers::SparseMatrix& A,
                       const TrilinosWrappers::PreconditionAMG& amg, double eps,
                       const std::vector<VectorType>& Q, VectorType& w, VectorType& b,
                       ApparentTensor& r) const {
    SolverControl ctl(20000, std::max(1e-300, o_.relative_tolerance * b.l2_norm()));
    SolverCG<VectorType> cg(ctl);
    if (floating(bc)) {
      for (const auto& q : Q) b.add(-(q * b), q); // remove round-off in the equilibrium
      cg.solve(FloatingOperator<VectorType>{A, eps, Q}, w, b, amg);
    } else
      cg.solve(A, w, b, amg);
    r.iterations[std::size_t(k)] = ctl.last_step();
  }

  // Reduced-system direct solve (WindowFamily): free dofs of the pattern's constraints (which
  // only fix dofs to zero), the dense matrix assembled from the element matrices, Eigen's LLT
  // (SPD: every pattern removes the rigid modes), all load cases of the pattern at once. The
  // same linear system as solve_serial, so the tensors agree to round-off (tested to 1e-12).
  static constexpr int dense_max_free = 1500;
  void solve_dense(BoundaryCondition bc, int pat, const std::vector<int>& loads,
                   const AffineConstraints<double>& cons, ApparentTensor& r) {
    const auto& red = reduced_.at({int(bc), pat}); // built by prepare()
    if (red.n > dense_max_free) {
      solve_serial(bc, loads, cons, r);
      return;
    }
    const int n = red.n;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    std::vector<int> ri(dpc_);
    std::size_t c = 0;
    for (const auto& cell : dof_.active_cell_iterators()) {
      for (unsigned i = 0; i < dpc_; ++i) ri[i] = red.index[cell_dofs_[c * dpc_ + i]];
      const auto& K = Ke_[std::size_t(cell_material_[cell->user_index()])];
      for (unsigned j = 0; j < dpc_; ++j) {
        if (ri[j] < 0) continue;
        for (unsigned i = 0; i < dpc_; ++i)
          if (ri[i] >= 0) A(ri[i], ri[j]) += K(i, j);
      }
      ++c;
    }
    Eigen::LLT<Eigen::MatrixXd> llt(A);
    if (llt.info() != Eigen::Success)
      throw std::runtime_error("window solve: reduced matrix not positive definite");
    Eigen::MatrixXd B(n, Eigen::Index(loads.size()));
    std::vector<Vector<double>> full(loads.size(), Vector<double>(dofs()));
    for (std::size_t l = 0; l < loads.size(); ++l) {
      assemble_rhs(bc, loads[l], cons, full[l]);
      for (std::size_t i = 0; i < dofs(); ++i)
        if (red.index[i] >= 0) B(red.index[i], Eigen::Index(l)) = full[l][i];
    }
    const Eigen::MatrixXd X = llt.solve(B);
    for (std::size_t l = 0; l < loads.size(); ++l) {
      Vector<double>& w = full[l];
      for (std::size_t i = 0; i < dofs(); ++i)
        w[i] = red.index[i] >= 0 ? X(red.index[i], Eigen::Index(l)) : 0.;
      cons.distribute(w);
      averages(bc, loads[l], w, r);
    }
  }

  void solve_serial(BoundaryCondition bc, const std::vector<int>& loads,
                    const AffineConstraints<double>& cons, ApparentTensor& r) const {
    SparseMatrix<double> A(sparsity_);
    std::vector<types::global_dof_index> idx(dpc_);
    for (const auto& cell : dof_.active_cell_iterators()) {
      cell->get_dof_indices(idx);
      cons.distribute_local_to_global(Ke_[std::size_t(cell_material_[cell->user_index()])], idx, A);
    }
    const bool direct = direct_solve();
    const double eps = floating(bc) ? floating_shift() : 0.;
    for (std::size_t i = 0; eps > 0. && i < dofs(); ++i) A.add(i, i, eps);
    SparseDirectUMFPACK lu;
    const SelfCommunicator self; // outlives the Trilinos matrix and the AMG built on it
    std::unique_ptr<TrilinosWrappers::SparseMatrix> tm; // iterative solves only
    SerializedAMG amg_holder;
    auto& amg = amg_holder.amg;
    std::vector<Vector<double>> Q;
    if (direct)
      lu.initialize(A);
    else {
      const IndexSet all = complete_index_set(dofs());
      {
        std::lock_guard<std::mutex> lock(comm_self_mutex()); // see SelfCommunicator
        tm = std::make_unique<TrilinosWrappers::SparseMatrix>();
      }
      tm->reinit(all, all, A, self.get());
      A.clear(); // Trilinos holds its own copy: keep one matrix per concurrent solve
      initialize_amg(amg, *tm, cons);
      if (eps > 0.) Q = orthonormal_rigid_modes(Vector<double>(dofs()));
    }
    for (int k : loads) {
      Vector<double> b(dofs()), w(dofs());
      assemble_rhs(bc, k, cons, b);
      if (direct) {
        w = b;
        lu.solve(w);
      } else
        solve_iterative(bc, k, *tm, amg, eps, Q, w, b, r);
      cons.distribute(w);
      averages(bc, k, w, r);
    }
  }

  void solve_distributed(BoundaryCondition bc, const std::vector<int>& loads,
                         const AffineConstraints<double>& cons, ApparentTensor& r) const {
    TrilinosWrappers::SparseMatrix A;
    A.reinit(owned_, owned_, *dsparsity_, comm_);
    std::vector<types::global_dof_index> idx(dpc_);
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      cell->get_dof_indices(idx);
      cons.distribute_local_to_global(Ke_[std::size_t(cell_material_[cell->user_index()])], idx, A);
    }
    A.compress(VectorOperation::add);
    const double eps = floating(bc) ? floating_shift() : 0.;
    if (eps > 0.) {
      for (const auto i : owned_) A.add(i, i, eps);
      A.compress(VectorOperation::add);
    }
    SerializedAMG amg_holder;
    auto& amg = amg_holder.amg;
    initialize_amg(amg, A, cons);
    std::vector<TrilinosWrappers::MPI::Vector> Q;
    if (eps > 0.) Q = orthonormal_rigid_modes(TrilinosWrappers::MPI::Vector(owned_, comm_));
    for (int k : loads) {
      TrilinosWrappers::MPI::Vector b(owned_, comm_), w(owned_, comm_);
      assemble_rhs(bc, k, cons, b);
      b.compress(VectorOperation::add);
      solve_iterative(bc, k, A, amg, eps, Q, w, b, r);
      cons.distribute(w);
      TrilinosWrappers::MPI::Vector ghosted(owned_, relevant_, comm_);
      ghosted = w;
      averages(bc, k, ghosted, r);
    }
  }

  // Constraint pattern id of load case k under bc (load cases with equal ids share a matrix).
  int pattern(BoundaryCondition bc, int k) const {
    if (bc != BoundaryCondition::dt) return 0;
    if (o_.physics == Physics::scalar) return k;
    return k < dim ? 0 : k; // all normal loads share one pattern; each shear its own
  }
  void fix(types::boundary_id id, int comp, AffineConstraints<double>& c) const {
    ComponentMask mask(unsigned(ncomp_), false);
    mask.set(unsigned(comp), true);
    VectorTools::interpolate_boundary_values(
        dof_, id, Functions::ZeroFunction<dim>(unsigned(ncomp_)), c, mask);
  }
  void make_constraints(BoundaryCondition bc, int k, AffineConstraints<double>& c) const {
    if (bc == BoundaryCondition::d) {
      for (int f = 0; f < 2 * dim; ++f)
        for (int comp = 0; comp < ncomp_; ++comp) fix(types::boundary_id(f), comp, c);
    } else if (bc == BoundaryCondition::t && !floating(bc)) {
      // minimal pin: origin fully; elasticity: (L,0[,0]) in y [and z], (0,L,0) in z (3D)
      std::vector<std::pair<Point<dim>, std::vector<int>>> pins;
      Point<dim> o, ex, ey;
      ex[0] = double(n_[0]);
      ey[1] = double(n_[1]);
      std::vector<int> all;
      for (int comp = 0; comp < ncomp_; ++comp) all.push_back(comp);
      pins.push_back({o, all});
      if (o_.physics == Physics::elasticity) {
        pins.push_back({ex, dim == 2 ? std::vector<int>{1} : std::vector<int>{1, 2}});
        if (dim == 3) pins.push_back({ey, {2}});
      }
      for (const auto& cell : dof_.active_cell_iterators()) {
        if (cell->is_artificial()) continue;
        for (unsigned v = 0; v < GeometryInfo<dim>::vertices_per_cell; ++v)
          for (const auto& [p, comps] : pins)
            if (cell->vertex(v).distance(p) < 1e-9)
              for (int comp : comps) {
                const auto dof = cell->vertex_dof_index(v, unsigned(comp));
                if (!c.is_constrained(dof)) c.add_line(dof);
              }
      }
    } else if (bc == BoundaryCondition::t) {
      return; // floating: rigid modes handled in the operator
    } else if (o_.physics == Physics::scalar) {
      fix(types::boundary_id(2 * k), 0, c); // faces normal to the load direction
      fix(types::boundary_id(2 * k + 1), 0, c);
    } else if (k < dim) {
      for (int a = 0; a < dim; ++a) { // normal displacement on every face, zero shear traction
        fix(types::boundary_id(2 * a), a, c);
        fix(types::boundary_id(2 * a + 1), a, c);
      }
    } else {
      const auto [a, b] = voigt_pair(k, dim);
      for (int f = 0; f < 2; ++f) {
        fix(types::boundary_id(2 * a + f), b, c); // u_b = gamma/2 x_a on faces normal to a
        fix(types::boundary_id(2 * b + f), a, c); // u_a = gamma/2 x_b on faces normal to b
        for (int cc = 0; cc < dim; ++cc)
          if (cc != a && cc != b) fix(types::boundary_id(2 * cc + f), cc, c); // u_c = 0
      }
    }
  }
  template <class VectorType>
  void assemble_rhs(BoundaryCondition bc, int k, const AffineConstraints<double>& cons,
                    VectorType& b) const {
    // d, dt: -int B^T D eps0 (lifting u = eps0 x + w); t: int B^T sigma0 (= int_dV v . sigma0 n)
    std::vector<Vector<double>> fe_rhs;
    for (const auto& D : D_) {
      Vector<double> f(dpc_);
      for (unsigned q = 0; q < nq_; ++q)
        for (unsigned i = 0; i < dpc_; ++i) {
          const double load = bc == BoundaryCondition::t ? Bq(q, i, k) : 0.;
          double s = 0.;
          if (bc != BoundaryCondition::t)
            for (int a = 0; a < nv_; ++a) s -= Bq(q, i, a) * D[std::size_t(a * nv_ + k)];
          f[i] += (s + load) * JxW_[q];
        }
      fe_rhs.push_back(f);
    }
    std::vector<types::global_dof_index> idx(dpc_);
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      cell->get_dof_indices(idx);
      cons.distribute_local_to_global(fe_rhs[std::size_t(cell_material_[cell->user_index()])], idx,
                                      b);
    }
  }
  template <class VectorType>
  void averages(BoundaryCondition bc, int k, const VectorType& w, ApparentTensor& r) const {
    // se (nv), ss (nv), energy: summed over this rank's cells, then over the ranks
    std::vector<double> sums(std::size_t(2 * nv_ + 1), 0.);
    double* se = sums.data();
    double* ss = sums.data() + nv_;
    double& energy = sums[std::size_t(2 * nv_)];
    std::vector<types::global_dof_index> idx(dpc_);
    std::vector<double> eps(static_cast<std::size_t>(nv_), 0.), we(dpc_, 0.);
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      cell->get_dof_indices(idx);
      for (unsigned i = 0; i < dpc_; ++i) we[i] = w[idx[i]];
      const auto& D = D_[std::size_t(cell_material_[cell->user_index()])];
      for (unsigned q = 0; q < nq_; ++q) {
        for (int a = 0; a < nv_; ++a) {
          double e = bc == BoundaryCondition::t ? 0. : (a == k ? 1. : 0.);
          for (unsigned i = 0; i < dpc_; ++i) e += Bq(q, i, a) * we[i];
          eps[a] = e;
        }
        for (int a = 0; a < nv_; ++a) {
          double s = 0.;
          for (int b = 0; b < nv_; ++b) s += D[std::size_t(a * nv_ + b)] * eps[b];

          se[a] += eps[a] * JxW_[q];
          ss[a] += s * JxW_[q];
          energy += s * eps[a] * JxW_[q];
        }
      }
    }
    if (distributed_)
      MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, comm_);
    for (int a = 0; a < nv_; ++a) {
      se[a] /= volume_;
      ss[a] /= volume_;
      r.mean_strain[std::size_t(a * nv_ + k)] = se[a];
      r.mean_stress[std::size_t(a * nv_ + k)] = ss[a];
    }
    r.energy[std::size_t(k)] = energy / volume_;
    // Hill-Mandel: (1/V) int_dV (t - sigma0 n).(u - eps0 x) = <sigma.eps> - sigma0.<eps>
    // - <sigma>.eps0 + sigma0.eps0. d: <eps> = eps0 -> <sigma.eps> - <sigma>.<eps>; t: <sigma> =
    // sigma0, the same. dt (mixed identity): the product vanishes pointwise for every sigma0
    // that the natural parts allow (a free multiple of the load direction), which forces
    // <eps>_k = eps0_k and leaves <sigma.eps> - <sigma>.eps0 = <sigma.eps> - <sigma>_k.
    r.hill_mandel[std::size_t(k)] =
        energy / volume_ - (bc == BoundaryCondition::t ? se[std::size_t(k)] : ss[std::size_t(k)]);
  }
};

// Teuchos keeps a global stack of timers that Epetra's timed calls push and pop; solves on
// several threads interleave on it and Teuchos throws. Nothing here reads those timers.
void disable_trilinos_stacked_timer() {
  static std::once_flag once;
  std::call_once(once, [] { Teuchos::TimeMonitor::setStackedTimer(Teuchos::null); });
}

template <int dim>
WindowResult solve_with(WindowSolver<dim>& s, const Microstructure& m, const WindowOptions& o,
                        const std::vector<BoundaryCondition>& bcs, bool distributed,
                        std::chrono::steady_clock::time_point t0);

template <int dim>
WindowResult solve_dim(const Microstructure& m, const WindowOptions& o,
                       const std::vector<BoundaryCondition>& bcs, MPI_Comm comm, bool distributed) {
  const auto t0 = std::chrono::steady_clock::now();
  disable_trilinos_stacked_timer();
  WindowSolver<dim> s(m, o, comm, distributed);
  s.set_materials(m);
  s.prepare(bcs);
  return solve_with(s, m, o, bcs, distributed, t0);
}

// The BC types of one window on a prepared solver (mesh, materials and constraints set).
template <int dim>
WindowResult solve_with(WindowSolver<dim>& s, const Microstructure& m, const WindowOptions& o,
                        const std::vector<BoundaryCondition>& bcs, bool distributed,
                        std::chrono::steady_clock::time_point t0) {
  WindowResult r;
  r.dofs = s.dofs();
  r.cells = s.cells();
  r.density = m.mean_density();
  // The boundary-condition types are independent solves over shared read-only data: run them
  // concurrently when threads are free and the window is large (small windows are already
  // spread over threads by the callers). Each result depends only on its own solve. Distributed
  // solves stay in sequence: their collective MPI calls must come in the same order on all ranks.
  r.tensors.resize(bcs.size());
  const bool concurrent = !distributed && o.concurrent_bcs && s.dofs() > 20000 &&
                          omp_get_max_threads() > 1 && !omp_in_parallel();
  std::exception_ptr failure; // exceptions must not leave the parallel region
#pragma omp parallel for schedule(dynamic) if (concurrent)
  for (std::size_t b = 0; b < bcs.size(); ++b) {
    try {
      r.tensors[b] = s.solve(bcs[b]);
    } catch (...) {
#pragma omp critical(periscale_window_failure)
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void validate_window_options(const Microstructure& m, const WindowOptions& o) {
  m.validate();
  if (o.elements_per_pixel < 1)
    throw InvalidParameter("window/elements_per_pixel", std::to_string(o.elements_per_pixel),
                           ">= 1");
}

} // namespace

WindowResult solve_window(const Microstructure& m, const WindowOptions& o,
                          const std::vector<BoundaryCondition>& bcs) {
  validate_window_options(m, o);
  return m.dim == 2 ? solve_dim<2>(m, o, bcs, MPI_COMM_SELF, false)
                    : solve_dim<3>(m, o, bcs, MPI_COMM_SELF, false);
}

WindowResult solve_window_distributed(const Microstructure& m, const WindowOptions& o,
                                      const std::vector<BoundaryCondition>& bcs, MPI_Comm comm) {
  validate_window_options(m, o);
  // deal.II's MPI_InitFinalize would quiet p4est's log; our programs initialize MPI themselves
  static std::once_flag quiet;
  std::call_once(quiet, [] {
    sc_init(MPI_COMM_WORLD, 0, 0, nullptr, SC_LP_SILENT);
    p4est_init(nullptr, SC_LP_SILENT);
  });
  if (o.solver == LinearSolver::direct)
    throw InvalidParameter("window/solver", "direct",
                           "automatic|cg_amg (a distributed window is solved with CG + AMG)");
  return m.dim == 2 ? solve_dim<2>(m, o, bcs, comm, true) : solve_dim<3>(m, o, bcs, comm, true);
}

struct WindowFamily::Impl {
  WindowOptions options;
  std::unique_ptr<WindowSolver<2>> s2;
  std::unique_ptr<WindowSolver<3>> s3;
  std::vector<BoundaryCondition> prepared;
};

WindowFamily::WindowFamily(const Microstructure& shape, const WindowOptions& o)
    : impl_(std::make_unique<Impl>()) {
  validate_window_options(shape, o);
  disable_trilinos_stacked_timer();
  impl_->options = o;
  if (shape.dim == 2)
    impl_->s2 = std::make_unique<WindowSolver<2>>(shape, o, MPI_COMM_SELF, false);
  else
    impl_->s3 = std::make_unique<WindowSolver<3>>(shape, o, MPI_COMM_SELF, false);
  if (impl_->s2) impl_->s2->use_dense_direct(true);
  if (impl_->s3) impl_->s3->use_dense_direct(true);
}
WindowFamily::~WindowFamily() = default;
WindowFamily::WindowFamily(WindowFamily&&) noexcept = default;

WindowResult WindowFamily::solve(const Microstructure& m,
                                 const std::vector<BoundaryCondition>& bcs) {
  const auto t0 = std::chrono::steady_clock::now();
  m.validate();
  auto run = [&](auto& s) {
    s.set_materials(m); // throws if m has another shape than the family
    if (bcs != impl_->prepared) {
      s.prepare(bcs);
      impl_->prepared = bcs;
    }
    return solve_with(s, m, impl_->options, bcs, false, t0);
  };
  return impl_->s2 ? run(*impl_->s2) : run(*impl_->s3);
}

} // namespace periscale::homogenization
