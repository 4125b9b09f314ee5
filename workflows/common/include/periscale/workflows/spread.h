#pragma once
// Independent jobs spread over the MPI ranks of MPI_COMM_WORLD, e.g. the windows of a bounds
// study. Job j writes its per_job values into its own slot of one buffer, which is then summed
// over the ranks (every other rank left the slot at zero), so the result does not depend on the
// rank or thread count. The first exception a job throws is rethrown after the loop, on the rank
// that caught it. How the jobs are spread (SpreadMode):
//   threads:   round robin over the ranks, and over OpenMP threads inside a rank;
//   serial:    round robin over the ranks, one job after another inside a rank (a job that uses
//              the rank's threads itself, e.g. a threaded solver whose sums depend on them);
//   all_ranks: every rank runs every job together (a job solved by all ranks, e.g. on a
//              distributed mesh); rank 0's values are kept.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace periscale::workflows {

enum class SpreadMode { threads, serial, all_ranks };

std::vector<double> run_spread(std::size_t jobs, std::size_t per_job, const std::string& stage,
                               const std::function<void(std::size_t job, double* slot)>& run,
                               SpreadMode mode = SpreadMode::threads);

} // namespace periscale::workflows
