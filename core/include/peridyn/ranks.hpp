// The process's place among MPI ranks. MPI is initialised only when a launcher
// (mpirun, srun) started the process: a plain `peridyn run` and every in-process
// user of the library (the server, the tests) stay one rank and never touch MPI.
#pragma once

namespace peridyn {

class RankSession {
public:
    // Initialises MPI (threads funnelled to the main thread) when built with MPI
    // and launched by mpirun or srun; otherwise a single rank.
    RankSession(int& argc, char**& argv);
    ~RankSession();  // MPI_Finalize when it initialised MPI
    RankSession(const RankSession&) = delete;
    RankSession& operator=(const RankSession&) = delete;
};

int rank_index();  // 0 on a single rank
int rank_count();  // 1 unless MPI is initialised with more ranks
bool built_with_mpi();
// Ends every rank of the run with this exit code (MPI_Abort), or the process alone.
[[noreturn]] void abort_all_ranks(int exit_code);
// True on every rank when any rank passes true (a collective: every rank must call it).
bool any_rank(bool value);

}  // namespace peridyn
