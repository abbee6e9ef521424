// Data-parallel training across processes (and machines) on MPI: the one place rayonet talks
// to MPI. A Communicator is what the trainer needs (rank, size, sums, broadcast, barrier); a
// single-process one stands in when rayonet was built without MPI (-DRAYONET_MPI=OFF) or was
// not launched by mpirun, so plain `rayonet train` never initialises MPI.
//
// Faults: MPI's error handler is MPI_ERRORS_RETURN (an MPI error becomes an Error naming the
// call), and a watchdog thread ends the process with a message when one collective has not
// finished within the timeout (a rank that died or hangs), so the job ends instead of hanging.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace rayonet {

class Communicator {
 public:
  virtual ~Communicator() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  virtual int local_rank() const = 0;  // among the ranks on this machine (picks the device)
  virtual std::string backend() const = 0;  // "mpi" or "single"
  // In place: every rank gets the elementwise sum over ranks. `what` names the call in errors.
  virtual void allreduce_sum(float* values, std::size_t n, const char* what) = 0;
  virtual void allreduce_sum(double* values, std::size_t n, const char* what) = 0;
  // In place: every rank gets root's bytes.
  virtual void broadcast(void* bytes, std::size_t n, int root, const char* what) = 0;
  virtual void barrier(const char* what) = 0;
  // Ends every rank of the job at once (MPI_Abort), for an error on one rank that the others
  // would otherwise wait for in their next collective. The single-process one exits.
  [[noreturn]] virtual void abort(int code) = 0;
  // Bucketed sum of a large float array with the next bucket's preparation overlapped:
  // fill(offset, count, dst) writes values [offset, offset + count) into dst (e.g. reads them
  // from the device) while the previous bucket is being summed; done(offset, count, src)
  // receives a summed bucket. Buckets are `bucket` values (the last may be shorter).
  virtual void allreduce_sum_buckets(std::size_t n, std::size_t bucket,
                                     const std::function<void(std::size_t, std::size_t, float*)>& fill,
                                     const std::function<void(std::size_t, std::size_t, const float*)>& done,
                                     const char* what);
};

// True when this process was started by mpirun / mpiexec (Open MPI, MPICH or a PMIx launcher).
bool launched_by_mpi();
// True when rayonet was built with MPI.
bool built_with_mpi();

// MPI when built with it and launched by mpirun (MPI_Init on the first call; MPI_Finalize at
// exit), else the single-process communicator. timeout_s bounds each collective (watchdog);
// 0 disables the watchdog.
std::shared_ptr<Communicator> make_communicator(double timeout_s = 300);
// The single-process communicator (rank 0 of 1), e.g. for tests.
std::shared_ptr<Communicator> single_process_communicator();

}  // namespace rayonet
