#include "mpi_comm.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "peridyn/ranks.hpp"

#if defined(PERIDYN_HAVE_MPI)
#include <mpi.h>
#endif

namespace peridyn {

namespace {
#if defined(PERIDYN_HAVE_MPI)
bool initialised_here = false;

// mpirun (Open MPI, MPICH) and srun (PMI, PMIx) announce the rank in the environment.
bool launched_by_mpi() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
        if (std::getenv(v)) return true;
    return false;
}

bool mpi_active() {
    int init = 0, fin = 0;
    MPI_Initialized(&init);
    MPI_Finalized(&fin);
    return init && !fin;
}
#endif
}  // namespace

RankSession::RankSession(int& argc, char**& argv) {
#if defined(PERIDYN_HAVE_MPI)
    if (!launched_by_mpi() || mpi_active()) return;
    int provided = 0;
    // OpenMP threads compute between MPI calls; only the main thread talks to MPI.
    if (MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
        throw std::runtime_error("MPI_Init_thread failed");
    initialised_here = true;
#else
    (void)argc, (void)argv;
#endif
}

RankSession::~RankSession() {
#if defined(PERIDYN_HAVE_MPI)
    if (initialised_here && mpi_active()) MPI_Finalize();
#endif
}

int rank_index() { return detail::Comm().rank(); }
int rank_count() { return detail::Comm().size(); }

bool built_with_mpi() {
#if defined(PERIDYN_HAVE_MPI)
    return true;
#else
    return false;
#endif
}

void abort_all_ranks(int exit_code) {
#if defined(PERIDYN_HAVE_MPI)
    if (mpi_active() && detail::Comm().distributed()) MPI_Abort(MPI_COMM_WORLD, exit_code);
#endif
    std::exit(exit_code);
}

bool any_rank(bool value) { return detail::Comm().any(value); }

namespace detail {

Comm::Comm() {
#if defined(PERIDYN_HAVE_MPI)
    if (mpi_active()) {
        MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
        MPI_Comm_size(MPI_COMM_WORLD, &size_);
    }
#endif
}

#if defined(PERIDYN_HAVE_MPI)
namespace {
template <class T>
MPI_Datatype type_of();
template <>
MPI_Datatype type_of<double>() {
    return MPI_DOUBLE;
}
template <>
MPI_Datatype type_of<std::int64_t>() {
    return MPI_INT64_T;
}

template <class T>
void all_reduce(T* v, int n, MPI_Op op, int size) {
    if (size > 1) MPI_Allreduce(MPI_IN_PLACE, v, n, type_of<T>(), op, MPI_COMM_WORLD);
}

template <class T>
std::vector<T> gather_impl(const std::vector<T>& local, int rank, int size, bool all) {
    if (size == 1) return local;
    const int mine = static_cast<int>(local.size());
    std::vector<int> counts(size), displs(size, 0);
    if (all)
        MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    else
        MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::int64_t total = 0;
    for (int r = 0; r < size; ++r) {
        displs[r] = static_cast<int>(total);
        total += counts[r];
    }
    if (total > std::int64_t(1) << 31)
        throw std::length_error("gathering " + std::to_string(total) +
                                " values exceeds MPI's int counts");
    std::vector<T> out(all || rank == 0 ? total : 0);
    if (all)
        MPI_Allgatherv(local.data(), mine, type_of<T>(), out.data(), counts.data(), displs.data(),
                       type_of<T>(), MPI_COMM_WORLD);
    else
        MPI_Gatherv(local.data(), mine, type_of<T>(), out.data(), counts.data(), displs.data(),
                    type_of<T>(), 0, MPI_COMM_WORLD);
    return out;
}
}  // namespace

void Comm::sum(double* v, int n) const { all_reduce(v, n, MPI_SUM, size_); }
void Comm::sum(std::int64_t* v, int n) const { all_reduce(v, n, MPI_SUM, size_); }
void Comm::max(double* v, int n) const { all_reduce(v, n, MPI_MAX, size_); }
void Comm::max(std::int64_t* v, int n) const { all_reduce(v, n, MPI_MAX, size_); }
bool Comm::any(bool v) const {
    std::int64_t x = v ? 1 : 0;
    max(&x, 1);
    return x != 0;
}
void Comm::broadcast(std::int64_t* v, int n) const {
    if (size_ > 1) MPI_Bcast(v, n, MPI_INT64_T, 0, MPI_COMM_WORLD);
}
std::vector<double> Comm::all_gather(const std::vector<double>& l) const {
    return gather_impl(l, rank_, size_, true);
}
std::vector<std::int64_t> Comm::all_gather(const std::vector<std::int64_t>& l) const {
    return gather_impl(l, rank_, size_, true);
}
std::vector<double> Comm::gather(const std::vector<double>& l) const {
    return gather_impl(l, rank_, size_, false);
}
std::vector<std::int64_t> Comm::gather(const std::vector<std::int64_t>& l) const {
    return gather_impl(l, rank_, size_, false);
}

void Comm::exchange(const std::vector<int>& peers, const std::vector<std::vector<double>>& send,
                    std::vector<std::vector<double>>& recv) const {
    if (peers.empty()) return;
    std::vector<MPI_Request> req(2 * peers.size());
    for (std::size_t k = 0; k < peers.size(); ++k)
        MPI_Irecv(recv[k].data(), static_cast<int>(recv[k].size()), MPI_DOUBLE, peers[k], 17,
                  MPI_COMM_WORLD, &req[k]);
    for (std::size_t k = 0; k < peers.size(); ++k)
        MPI_Isend(send[k].data(), static_cast<int>(send[k].size()), MPI_DOUBLE, peers[k], 17,
                  MPI_COMM_WORLD, &req[peers.size() + k]);
    MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
}
#else
void Comm::sum(double*, int) const {}
void Comm::sum(std::int64_t*, int) const {}
void Comm::max(double*, int) const {}
void Comm::max(std::int64_t*, int) const {}
bool Comm::any(bool v) const { return v; }
void Comm::broadcast(std::int64_t*, int) const {}
std::vector<double> Comm::all_gather(const std::vector<double>& l) const { return l; }
std::vector<std::int64_t> Comm::all_gather(const std::vector<std::int64_t>& l) const { return l; }
std::vector<double> Comm::gather(const std::vector<double>& l) const { return l; }
std::vector<std::int64_t> Comm::gather(const std::vector<std::int64_t>& l) const { return l; }
void Comm::exchange(const std::vector<int>& peers, const std::vector<std::vector<double>>&,
                    std::vector<std::vector<double>>&) const {
    if (!peers.empty()) throw std::logic_error("neighbour exchange without MPI");
}
#endif

}  // namespace detail
}  // namespace peridyn
