#pragma once
// MPI for the whole process: every workflow's main starts one MpiSession first, and MPI ends
// when main returns, on every path (an early return after --help, the non-zero ranks' exit
// before the report, an error), after every object that holds MPI resources is gone.
namespace periscale::workflows {

class MpiSession {
public:
  // funneled: only the main thread calls MPI. multiple: window solves on OpenMP threads call
  // deal.II/Trilinos, which call MPI inside them (with less they fall back to one thread).
  enum class Threads { funneled, multiple };
  MpiSession(int& argc, char**& argv, Threads threads = Threads::funneled);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }   // in MPI_COMM_WORLD
  int ranks() const { return ranks_; } // size of MPI_COMM_WORLD
  void barrier() const;
  [[noreturn]] void abort(int code) const; // every rank stops (one rank failed mid-run)

private:
  int rank_ = 0, ranks_ = 1;
};

} // namespace periscale::workflows
