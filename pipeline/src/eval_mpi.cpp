#include "mocap/pipeline/eval_mpi.h"

#include "mocap/error.h"

#include <fmt/format.h>
#include <mpi.h>

#include <chrono>
#include <cstdlib>
#include <thread>

namespace mocap::pipeline {

namespace {
constexpr int kRequest = 1;  // worker -> rank 0: {the run it finished (-1: none yet), its exit code}
constexpr int kAssign = 2;   // rank 0 -> worker: the next run's index (-1: no more)
}  // namespace

bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMI_RANK", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) return true;
  return false;
}

int run_suite_mpi(const Suite& s, const EvalOptions& o, int& argc, char**& argv, bool& root) {
  const auto t0 = std::chrono::steady_clock::now();
  auto since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  if (MPI_Init(&argc, &argv) != MPI_SUCCESS) throw Error("mocap-eval: MPI_Init failed");
  struct Finalize {
    ~Finalize() { MPI_Finalize(); }
  } finalize;
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  root = rank == 0;
  int failed = 0;
  if (rank != 0) {
    // A worker: ask, run, report, until told there is no more.
    const auto runs = expand(s, o.out);
    int finished[2] = {-1, 0};
    for (;;) {
      MPI_Send(finished, 2, MPI_INT, 0, kRequest, MPI_COMM_WORLD);
      int index = -1;
      MPI_Recv(&index, 1, MPI_INT, 0, kAssign, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (index < 0 || index >= int(runs.size())) break;
      RunOutcome m;
      finish_run(start_run(s, runs[std::size_t(index)], o), runs[std::size_t(index)], true, m);
      if (!o.quiet) print_run(s, runs[std::size_t(index)], m, rank, 0, 0);
      finished[0] = index;
      finished[1] = m.exit_code;
    }
  } else {
    // Rank 0: hands out runs as ranks ask, and runs its own share in between.
    SuitePlan plan = plan_suite(s, o);
    if (!o.quiet)
      fmt::print(
          "mocap-eval: {} runs ({} datasets x {} trackers x {} seeds), {} to do, over {} MPI ranks, one run at a time "
          "each, {} thread{} a run\n",
          plan.runs.size(), s.datasets.size(), s.trackers.size(), s.seeds.size(), plan.todo.size(), size, s.threads,
          s.threads == 1 ? "" : "s");
    std::fflush(stdout);
    std::size_t next = 0;
    int workers = size - 1, done = 0;
    int local_pid = -1;
    std::size_t local = 0;
    const int total = int(plan.todo.size());
    while (next < plan.todo.size() || local_pid >= 0 || workers > 0) {
      bool busy = false;
      if (local_pid < 0 && next < plan.todo.size()) {
        local = plan.todo[next++];
        local_pid = start_run(s, plan.runs[local], o);
        busy = true;
      }
      if (local_pid >= 0 && finish_run(local_pid, plan.runs[local], false, plan.results[local])) {
        local_pid = -1;
        if (!o.quiet) print_run(s, plan.runs[local], plan.results[local], ++done, total, since(t0));
        busy = true;
      }
      int flag = 0;
      MPI_Status st;
      MPI_Iprobe(MPI_ANY_SOURCE, kRequest, MPI_COMM_WORLD, &flag, &st);
      if (flag) {
        int finished[2] = {-1, 0};
        MPI_Recv(finished, 2, MPI_INT, st.MPI_SOURCE, kRequest, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (finished[0] >= 0 && finished[0] < int(plan.runs.size())) {
          ++done;
          plan.results[std::size_t(finished[0])] = run_result(plan.runs[std::size_t(finished[0])], finished[1]);
        }
        int index = -1;
        if (next < plan.todo.size()) index = int(plan.todo[next++]);
        else --workers;
        MPI_Send(&index, 1, MPI_INT, st.MPI_SOURCE, kAssign, MPI_COMM_WORLD);
        busy = true;
      }
      if (!busy) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // Every result is what its run wrote, with its exit code (as on one machine).
    write_report(s, plan.runs, plan.results, o.out);
    for (const auto& r : plan.results) failed += !r.ok;
  }
  MPI_Bcast(&failed, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return failed;
}

}  // namespace mocap::pipeline
