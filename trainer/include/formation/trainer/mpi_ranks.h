// The processes one `formation sweep` or `formation train` is spread over. Under mpirun (in a
// build with MPI) they are MPI's world; otherwise there is one process.
// - sweep: entry m of the seed list goes to rank m mod size. Only the seeds' results travel
//   between ranks (rank 0 gathers them), so the sweep's files do not depend on the rank count.
// - train: every rank runs the same environment, replay and sampling; each update's gradient
//   blocks are spread over the ranks through the par::RankGroup interface (maddpg::update), so
//   the weights do not depend on the rank count. Rank 0 alone writes the run directory.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "formation/par/rank_group.h"

namespace formation::trainer {

// This process's rank as mpirun/mpiexec announces it in the environment (Open MPI, PMI or
// PMIx), before any MPI call; -1 when not started by an MPI launcher.
int launcher_rank();
// True when the process was started by mpirun/mpiexec.
bool launched_by_mpi();
// True when this build links MPI (FORMATION_WITH_MPI).
bool built_with_mpi();

class MpiRanks final : public par::RankGroup {
 public:
  // Joins MPI's world when launched by mpirun in a build with MPI. Throws UsageError when
  // launched by mpirun with more than one rank in a build without MPI (every rank would train
  // every seed into the same files).
  MpiRanks();
  ~MpiRanks() override;
  MpiRanks(const MpiRanks&) = delete;
  MpiRanks& operator=(const MpiRanks&) = delete;

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  bool owns(std::size_t entry) const { return static_cast<int>(entry % size_) == rank_; }

  // Collective: every rank's bytes in rank order at rank 0, nothing elsewhere.
  std::vector<std::vector<std::byte>> gather_at_root(std::span<const std::byte> mine) const;
  // Collective: rank 0's value everywhere.
  int broadcast_from_root(int value) const;
  // Collective: at rank 0, the first non-empty text in rank order (empty elsewhere).
  std::string first_text_at_root(const std::string& mine) const;
  // Collective: returns when every rank has called it. Waits by sleeping (1 ms steps), not by
  // spinning as MPI's blocking collectives do: a rank whose seeds are done must not take a core
  // from the ranks still training.
  void wait_for_all() const;
  // Ends every rank of the job with this exit code (MPI_Abort); with one process, exits.
  [[noreturn]] void abort(int code) const;

  // par::RankGroup (MPI_Allgatherv of bytes; MPI_Allreduce with logical or). Blocking MPI
  // collectives: the ranks of one training run are all busy with the same iteration.
  void allgather(std::span<const std::byte> mine, std::span<std::byte> all,
                 std::span<const std::int64_t> counts) const override;
  bool any(bool mine) const override;

 private:
  int rank_ = 0;
  int size_ = 1;
  bool joined_ = false;
  mutable std::vector<int> gather_sizes_, gather_offsets_;  // allgather's, sized once
};

}  // namespace formation::trainer
