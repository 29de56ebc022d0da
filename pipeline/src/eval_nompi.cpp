// mocap built without MPI: a suite runs on this machine only.
#include "mocap/pipeline/eval_mpi.h"

#include "mocap/error.h"

namespace mocap::pipeline {

bool launched_by_mpi() { return false; }

int run_suite_mpi(const Suite&, const EvalOptions&, int&, char**&, bool&) {
  throw Error("mocap-eval: this mocap was built without MPI (MOCAP_MPI=OFF); run the suite without mpirun");
}

}  // namespace mocap::pipeline
