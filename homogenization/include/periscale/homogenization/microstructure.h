#pragma once
// Random microstructures on pixel/voxel grids (paper Sec. 3): each pixel carries a phase id and,
// for anisotropic phases, a grain index with an orientation. Plain C++ (no deal.II): the window
// solver maps pixels to finite elements.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace periscale::homogenization {

struct Phase {
  std::string name = "phase";
  double conductivity = 1.;  // scalar problems (anti-plane shear modulus / conductivity)
  double bulk_modulus = 1.;  // K [Pa] (isotropic elasticity)
  double shear_modulus = 1.; // G [Pa]
  double density = 1.;       // [kg/m^3]
  bool cubic = false;        // cubic crystal: c11, c12, c44 [Pa] in its own axes
  double c11 = 0., c12 = 0., c44 = 0.;
  // Finite-strain windows (finite_strain.h): an Ogden law of terms (ogden_mu [Pa], ogden_alpha
  // [1]); empty: neo-Hookean of shear_modulus and bulk_modulus. For an Ogden phase
  // shear_modulus is its initial shear modulus sum_p mu_p alpha_p / 2 (Phase::ogden sets it).
  // ogden_isochoric: the decoupled form on J^(-1/3)-scaled stretches; else the coupled one.
  std::vector<double> ogden_mu, ogden_alpha;
  bool ogden_isochoric = false;
  bool ogden() const { return !ogden_mu.empty(); }
  void validate(const std::string& prefix) const; // throws InvalidParameter
  // Tantalum single-crystal constants, room temperature (approximate literature values, e.g.
  // Featherston & Neighbours, Phys. Rev. 130 (1963)): c11 = 266, c12 = 158, c44 = 87 GPa;
  // density 16650 kg/m^3. A parameter wherever used.
  static Phase tantalum();
  // An Ogden phase (validated): shear_modulus = sum mu_p alpha_p / 2, conductivity = K.
  static Phase ogden_phase(const std::string& name, const std::vector<double>& mu,
                           const std::vector<double>& alpha, double bulk_modulus,
                           bool isochoric = false);
};

struct Microstructure {
  int dim = 2;
  std::array<std::size_t, 3> n{1, 1, 1}; // pixels per axis (axes >= dim: 1), C order, last fastest
  double pixel_size = 1.;                // [m]
  std::vector<std::int32_t> phase;       // per pixel, index into phases
  std::vector<std::int32_t> grain;       // per pixel grain id (orientation index), or empty
  std::vector<std::array<double, 3>> orientation; // per grain: Euler angles ZXZ [rad] (2D: first)
  std::vector<Phase> phases;
  double grain_size = 1.; // typical grain size d [m] (delta = L / d)
  std::size_t size() const { return n[0] * n[1] * n[2]; }
  std::size_t index(std::size_t i, std::size_t j, std::size_t k = 0) const {
    return (i * n[1] + j) * n[2] + k;
  }
  double volume_fraction(int p) const;
  double mean_density() const; // exact window average of the density
  void validate() const;
  // The sub-window of `size` pixels per axis starting at `first` (for tiling and partitions).
  Microstructure window(std::array<std::size_t, 3> first, std::array<std::size_t, 3> size) const;
};

// Random checkerboard: grains_per_side^dim square grains of pixels_per_grain^dim pixels, each
// phase 1 with probability p (else phase 0), independently (seeded).
Microstructure random_checkerboard(int dim, std::size_t grains_per_side,
                                   std::size_t pixels_per_grain, double p, const Phase& phase0,
                                   const Phase& phase1, std::uint64_t seed);
// Voronoi polycrystal: `grains` random seeds in the box, each pixel belongs to the nearest seed;
// every grain one phase with a uniformly random orientation (2D: rotation about z).
Microstructure voronoi_polycrystal(int dim, std::size_t pixels_per_side, std::size_t grains,
                                   const Phase& crystal, std::uint64_t seed);
// Matrix (phase 0) with random non-overlapping disks/spheres (phase 1) of given radius [pixels]
// up to volume fraction p (random sequential addition; stops after many failed attempts).
// periodic: distances by the minimum image, so disks wrap across the box and the centre density
// is uniform (a finite-box RSA packs more centres near the walls, fewer inside); windows cut
// from a periodic box are samples of one stationary medium of volume fraction p (the number of
// disks is rounded at random, so its expectation is p * box / disk volume, not rounded up).
Microstructure random_inclusions(int dim, std::size_t pixels_per_side, double radius_pixels,
                                 double p, const Phase& matrix, const Phase& inclusion,
                                 std::uint64_t seed, bool periodic = false);
// Two-phase medium from a thresholded Gaussian random field (randomfields; powered-exponential
// correlation with length lc_pixels, unit variance): phase 1 where the field exceeds the
// quantile 1 - p. exact_fraction: the sample's own quantile (every window holds exactly p);
// otherwise the normal distribution's, so that windows are samples of one stationary medium
// whose volume fraction fluctuates as it should.
Microstructure thresholded_gaussian(int dim, std::size_t pixels_per_side, double lc_pixels,
                                    double p, const Phase& phase0, const Phase& phase1,
                                    std::uint64_t seed, bool exact_fraction = true);
// Phase ids from an HDF5 dataset of shape (nx, ny[, nz]) (integers stored as numbers).
Microstructure read_microstructure_h5(const std::string& file, const std::string& dataset,
                                      const std::vector<Phase>& phases, double pixel_size);

} // namespace periscale::homogenization

namespace periscale::homogenization {
// Multi-phase random checkerboard: each grain independently phase q with probability
// fractions[q] (fractions sum to 1).
Microstructure random_multiphase_checkerboard(int dim, std::array<std::size_t, 3> grains,
                                              std::size_t pixels_per_grain,
                                              const std::vector<double>& fractions,
                                              const std::vector<Phase>& phases, std::uint64_t seed);
// A granite-like mineral assemblage (approximate handbook moduli and densities, Mavko, Mukerji
// & Dvorkin, The Rock Physics Handbook): quartz, plagioclase, K-feldspar, biotite; volume
// fractions 0.30, 0.35, 0.30, 0.05. Parameters wherever used.
std::vector<Phase> granite_minerals();
std::vector<double> granite_fractions();
} // namespace periscale::homogenization
