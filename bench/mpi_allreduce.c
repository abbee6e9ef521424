/* MPI_Allreduce (sum, in place) of the full-size network's gradient, 14,110,144 floats
 * (56.4 MB), as rayonet's trainer does it: in 16 MB buckets (4 Mi floats) and in one call.
 * Not part of the build (docs/BENCHMARKS.md#data-parallel-training-mpi):
 *   mpicc -O2 bench/mpi_allreduce.c -o /tmp/mpi_allreduce && mpirun -np 2 /tmp/mpi_allreduce [repeats]
 */
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int n = 14110144, bucket = 1 << 22, repeats = argc > 1 ? atoi(argv[1]) : 10;
  float* g = malloc(sizeof(float) * (size_t)n);
  for (int i = 0; i < n; ++i) g[i] = (float)(i % 1000) * 1e-3f;
  for (int mode = 0; mode < 2; ++mode) {
    double best = 1e30, total = 0;
    for (int r = 0; r < repeats + 1; ++r) {
      MPI_Barrier(MPI_COMM_WORLD);
      const double t0 = MPI_Wtime();
      if (mode == 0) {
        MPI_Allreduce(MPI_IN_PLACE, g, n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
      } else {
        for (int off = 0; off < n; off += bucket)
          MPI_Allreduce(MPI_IN_PLACE, g + off, n - off < bucket ? n - off : bucket, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
      }
      const double t = MPI_Wtime() - t0;
      if (r == 0) continue; /* warm-up */
      total += t;
      if (t < best) best = t;
    }
    if (rank == 0)
      printf("%d ranks, %s: best %.4f s, mean %.4f s over %d (%.2f GB/s of gradient)\n", size,
             mode == 0 ? "one call" : "16 MB buckets", best, total / repeats, repeats, 4.0 * n / best / 1e9);
  }
  /* a small allreduce, as batch norm's (2 C + 1 doubles, C = 512) */
  double s[1025] = {0}, best = 1e30;
  for (int r = 0; r < 201; ++r) {
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    MPI_Allreduce(MPI_IN_PLACE, s, 1025, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    const double t = MPI_Wtime() - t0;
    if (r > 0 && t < best) best = t;
  }
  if (rank == 0) printf("%d ranks, 1025 doubles (a BN layer's statistics): best %.1f us\n", size, best * 1e6);
  free(g);
  MPI_Finalize();
  return 0;
}
