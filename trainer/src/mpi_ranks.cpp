#include "formation/trainer/mpi_ranks.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

#include "formation/trainer/errors.h"

#if FORMATION_WITH_MPI
#include <mpi.h>
#endif

namespace formation::trainer {
namespace {

// -1 when none of the variables is set.
int first_number_of(std::initializer_list<const char*> names) {
  for (const char* name : names) {
    if (const char* v = std::getenv(name); v != nullptr) return std::atoi(v);
  }
  return -1;
}

#if !FORMATION_WITH_MPI
// The world size the launcher announces: 0 when unknown (PMIx sets a rank only), else >= 1.
int launcher_world_size() {
  return std::max(0, first_number_of({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}));
}
#endif

}  // namespace

int launcher_rank() { return first_number_of({"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"}); }

bool launched_by_mpi() { return launcher_rank() >= 0; }

bool built_with_mpi() { return FORMATION_WITH_MPI != 0; }

MpiRanks::MpiRanks() {
  if (!launched_by_mpi()) return;
#if FORMATION_WITH_MPI
  int provided = 0;
  // Only the main thread calls MPI; OpenMP and TBB workers never do.
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  joined_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
#else
  if (launcher_world_size() > 1 || launcher_rank() > 0) {
    throw UsageError(
        "started by mpirun with several ranks, but this formation was built without MPI "
        "(valid: one process, or a build with libopenmpi-dev installed, which tools/setup.sh "
        "does)");
  }
#endif
}

MpiRanks::~MpiRanks() {
#if FORMATION_WITH_MPI
  if (joined_) MPI_Finalize();
#endif
}

std::vector<std::vector<std::byte>> MpiRanks::gather_at_root(
    std::span<const std::byte> mine) const {
  std::vector<std::vector<std::byte>> all;
  if (!joined_) {
    all.emplace_back(mine.begin(), mine.end());
    return all;
  }
#if FORMATION_WITH_MPI
  const int my_count = static_cast<int>(mine.size());
  std::vector<int> counts(rank_ == 0 ? static_cast<std::size_t>(size_) : 0);
  MPI_Gather(&my_count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<int> offsets(counts.size());
  std::vector<std::byte> received;
  if (rank_ == 0) {
    long long total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      offsets[r] = static_cast<int>(total);
      total += counts[r];
    }
    received.resize(static_cast<std::size_t>(total));
  }
  MPI_Gatherv(mine.data(), my_count, MPI_BYTE, received.data(), counts.data(), offsets.data(),
              MPI_BYTE, 0, MPI_COMM_WORLD);
  for (std::size_t r = 0; r < counts.size(); ++r) {
    const auto* begin = received.data() + offsets[r];
    all.emplace_back(begin, begin + counts[r]);
  }
#endif
  return all;
}

int MpiRanks::broadcast_from_root(int value) const {
#if FORMATION_WITH_MPI
  if (joined_) MPI_Bcast(&value, 1, MPI_INT, 0, MPI_COMM_WORLD);
#endif
  return value;
}

std::string MpiRanks::first_text_at_root(const std::string& mine) const {
  const auto* bytes = reinterpret_cast<const std::byte*>(mine.data());
  for (const auto& text : gather_at_root({bytes, mine.size()})) {
    if (!text.empty()) return {reinterpret_cast<const char*>(text.data()), text.size()};
  }
  return {};
}

void MpiRanks::wait_for_all() const {
#if FORMATION_WITH_MPI
  if (!joined_) return;
  MPI_Request request = MPI_REQUEST_NULL;
  MPI_Ibarrier(MPI_COMM_WORLD, &request);
  int done = 0;
  while (MPI_Test(&request, &done, MPI_STATUS_IGNORE) == MPI_SUCCESS && done == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
#endif
}

void MpiRanks::abort(int code) const {
#if FORMATION_WITH_MPI
  if (joined_) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::exit(code);
}

void MpiRanks::allgather(std::span<const std::byte> mine, std::span<std::byte> all,
                         std::span<const std::int64_t> counts) const {
  if (!joined_ || size_ == 1) {
    std::copy(mine.begin(), mine.end(), all.begin());
    return;
  }
#if FORMATION_WITH_MPI
  std::vector<int>& sizes = gather_sizes_;
  std::vector<int>& offsets = gather_offsets_;
  sizes.resize(static_cast<std::size_t>(size_));
  offsets.resize(static_cast<std::size_t>(size_));
  long long total = 0;
  for (int r = 0; r < size_; ++r) {
    const std::int64_t n = counts[static_cast<std::size_t>(r)];
    // MPI counts are ints; an update's block results are far smaller (kilobytes).
    if (n < 0 || total + n > std::numeric_limits<int>::max()) {
      throw std::length_error("MpiRanks::allgather: more than 2^31 - 1 bytes");
    }
    sizes[static_cast<std::size_t>(r)] = static_cast<int>(n);
    offsets[static_cast<std::size_t>(r)] = static_cast<int>(total);
    total += n;
  }
  MPI_Allgatherv(mine.data(), static_cast<int>(mine.size()), MPI_BYTE, all.data(), sizes.data(),
                 offsets.data(), MPI_BYTE, MPI_COMM_WORLD);
#endif
}

bool MpiRanks::any(bool mine) const {
  int value = mine ? 1 : 0;
#if FORMATION_WITH_MPI
  if (joined_ && size_ > 1) {
    MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_INT, MPI_LOR, MPI_COMM_WORLD);
  }
#endif
  return value != 0;
}

}  // namespace formation::trainer
