// Collectives over the run's ranks (MPI_COMM_WORLD), or their one-rank
// equivalents when MPI is absent or not initialised. Every rank must make the
// same calls in the same order.
#pragma once

#include <cstdint>
#include <vector>

namespace peridyn::detail {

class Comm {
public:
    Comm();  // the world of this process: one rank unless MPI is initialised
    int rank() const { return rank_; }
    int size() const { return size_; }
    bool distributed() const { return size_ > 1; }

    void sum(double* values, int count) const;
    void sum(std::int64_t* values, int count) const;
    void max(double* values, int count) const;
    void max(std::int64_t* values, int count) const;
    double sum(double v) const { return sum(&v, 1), v; }
    std::int64_t sum(std::int64_t v) const { return sum(&v, 1), v; }
    double max(double v) const { return max(&v, 1), v; }
    bool any(bool v) const;
    void broadcast(std::int64_t* values, int count) const;  // from rank 0

    // Every rank's values, concatenated in rank order.
    std::vector<double> all_gather(const std::vector<double>& local) const;
    std::vector<std::int64_t> all_gather(const std::vector<std::int64_t>& local) const;
    // Rank 0: every rank's values concatenated in rank order; other ranks: empty.
    std::vector<double> gather(const std::vector<double>& local) const;
    std::vector<std::int64_t> gather(const std::vector<std::int64_t>& local) const;

    // Point-to-point exchange with neighbours: send[k] to peers[k] and receive
    // recv[k] (sized by the caller) from it, all at once (Irecv, Isend, Waitall).
    void exchange(const std::vector<int>& peers, const std::vector<std::vector<double>>& send,
                  std::vector<std::vector<double>>& recv) const;

private:
    int rank_ = 0, size_ = 1;
};

}  // namespace peridyn::detail
