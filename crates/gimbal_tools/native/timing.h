/* Helpers shared by pinger.c and udp.c: the monotonic clock and
 * nearest-rank quantiles of sorted round trips. */
#ifndef GIMBAL_NATIVE_TIMING_H
#define GIMBAL_NATIVE_TIMING_H

#include <stddef.h>
#include <stdint.h>
#include <time.h>

static inline int64_t now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static inline int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Quantile q of the sorted v[0..n) (nearest rank), or -1 for n == 0. */
static inline double quantile(const double *v, size_t n, double q) {
  if (n == 0) return -1.0;
  size_t r = (size_t)(q * (double)n + 0.999999);
  if (r < 1) r = 1;
  if (r > n) r = n;
  return v[r - 1];
}

#endif
