// mocap-eval over MPI (docs/cluster.md): rank 0 hands the suite's runs out one at a time to
// whichever rank asks (and runs its own share between), every rank runs each of its runs as a
// mocap-run process writing into the shared output folder, and rank 0 writes the report from
// what the runs wrote, the same report as a run on one machine.
#pragma once

#include "mocap/pipeline/eval.h"

namespace mocap::pipeline {

/// True when this process was started by an MPI launcher (mpirun, mpiexec, srun).
bool launched_by_mpi();

/// Runs the suite across the ranks of MPI_COMM_WORLD; every rank returns the number of runs
/// that failed (`root` says whether this is rank 0, which wrote the report). Initialises and
/// finalises MPI.
int run_suite_mpi(const Suite& suite, const EvalOptions& options, int& argc, char**& argv, bool& root);

}  // namespace mocap::pipeline
