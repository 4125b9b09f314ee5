// `--version`: what a result was computed with (the same revision is stamped into every file).
#include "periscale/workflows/app.h"

#include <deal.II/base/config.h>

#include <Eigen/Core>
#include <fftw3.h>
#include <gsl/gsl_version.h>
#include <hdf5.h>
#include <mpi.h>

#include <sstream>

#if __has_include(<petscversion.h>)
#include <petscversion.h>
#endif

#ifndef PERISCALE_VERSION
#define PERISCALE_VERSION "unknown"
#endif
#ifndef PERISCALE_BUILD_TYPE
#define PERISCALE_BUILD_TYPE "unknown"
#endif
#ifndef PERISCALE_TARGET_ISA
#define PERISCALE_TARGET_ISA "compiler default"
#endif

namespace periscale::workflows {

std::string version_text(const std::string& workflow) {
  std::ostringstream os;
  os << workflow << " (periscale " << PERISCALE_VERSION << ")\n"
     << "git revision:  " << git_revision() << "\n"
     << "build type:    " << PERISCALE_BUILD_TYPE << ", "
     << "GCC " << __VERSION__ << ", C++ " << __cplusplus << "\n"
     << "target ISA:    " << PERISCALE_TARGET_ISA
     << " (peridynamics bond kernel also built for x86-64-v3 and x86-64-v4, chosen at run time; "
        "PERISCALE_KERNEL_ISA overrides)\n";
#if defined(__x86_64__)
  __builtin_cpu_init();
  os << "this CPU:      avx2 " << (__builtin_cpu_supports("avx2") ? "yes" : "no") << ", avx512f "
     << (__builtin_cpu_supports("avx512f") ? "yes" : "no") << "\n";
#endif
  unsigned maj = 0, min = 0, rel = 0;
  H5get_libversion(&maj, &min, &rel);
  char mpi[MPI_MAX_LIBRARY_VERSION_STRING] = {};
  int len = 0;
  MPI_Get_library_version(mpi, &len);
  std::string mpi_line(mpi, std::size_t(len));
  if (const auto nl = mpi_line.find_first_of(",\n"); nl != std::string::npos) mpi_line.resize(nl);
  os << "deal.II:       " << DEAL_II_PACKAGE_VERSION
#ifdef DEAL_II_WITH_TRILINOS
     << ", Trilinos " << DEAL_II_TRILINOS_VERSION_MAJOR << "." << DEAL_II_TRILINOS_VERSION_MINOR
#endif
#ifdef DEAL_II_WITH_P4EST
     << ", p4est " << DEAL_II_P4EST_VERSION_MAJOR << "." << DEAL_II_P4EST_VERSION_MINOR
#endif
#ifdef PETSC_VERSION_MAJOR
     << ", PETSc " << PETSC_VERSION_MAJOR << "." << PETSC_VERSION_MINOR << "."
     << PETSC_VERSION_SUBMINOR
#endif
     << "\n"
     << "HDF5:          " << maj << "." << min << "." << rel
#ifdef H5_HAVE_PARALLEL
     << " (parallel)"
#endif
     << "\n"
     << "FFTW:          " << fftw_version << "\n"
     << "GSL:           " << GSL_VERSION << "\n"
     << "Eigen:         " << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "."
     << EIGEN_MINOR_VERSION << "\n"
     << "MPI:           " << mpi_line << "\n";
  return os.str();
}

} // namespace periscale::workflows
