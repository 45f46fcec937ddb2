/* The native pinger of gimbal_bench's latency phase: a C node on rcl with
 * Fast DDS that drives any IMU -> effort relay at a fixed rate and times
 * each round trip, so its own cost is small and the same for every relay.
 * Each sample: `joint_states` then `imu` (best effort, keep last 5, as a
 * sensor driver), the IMU stamped with the monotonic send time in ns; an
 * `effort` (reliable, keep last 10) carrying one of our stamps is the
 * answer, and its round trip is the receive time minus the stamp.
 *
 *   gimbal_native_pinger RATE_HZ N [WARMUP] [OUT]
 *
 * Waits up to 20 s for the relay to match, sends WARMUP samples (default
 * 200, not timed), then N timed ones, and waits 0.5 s for late answers.
 * Prints one JSON line (sent, received, p50_us, p99_us, max_us,
 * publish_p50_us); OUT, if given, gets every round trip in µs, one per
 * line, in sending order (lost ones as -1). Exit 2 if nothing matched.
 */
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <rcl/error_handling.h>
#include <rcl/rcl.h>
#include <rmw/qos_profiles.h>
#include <rosidl_runtime_c/primitives_sequence_functions.h>
#include <rosidl_runtime_c/string_functions.h>
#include <sensor_msgs/msg/imu.h>
#include <sensor_msgs/msg/joint_state.h>

#include "timing.h"

#define CHECK(x)                                                              \
  do {                                                                        \
    rcl_ret_t r_ = (x);                                                       \
    if (r_ != RCL_RET_OK) {                                                   \
      fprintf(stderr, "native_pinger: %s failed (%d): %s\n", #x, (int)r_,     \
              rcl_get_error_string().str);                                    \
      return 1;                                                               \
    }                                                                         \
  } while (0)

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: gimbal_native_pinger RATE_HZ N [WARMUP] [OUT]\n");
    return 1;
  }
  double rate = atof(argv[1]);
  long n = atol(argv[2]);
  long warm = argc > 3 ? atol(argv[3]) : 200;
  const char *out_path = argc > 4 ? argv[4] : NULL;
  if (!(rate > 0.0 && rate <= 100000.0) || n <= 0 || n > 10000000 || warm < 0) {
    fprintf(stderr, "native_pinger: RATE_HZ must be in (0, 100000], N in 1..=10000000, WARMUP >= 0 (got %s %s %ld)\n",
            argv[1], argv[2], warm);
    return 1;
  }
  rcl_allocator_t alloc = rcl_get_default_allocator();
  rcl_init_options_t init = rcl_get_zero_initialized_init_options();
  CHECK(rcl_init_options_init(&init, alloc));
  rcl_context_t ctx = rcl_get_zero_initialized_context();
  CHECK(rcl_init(0, NULL, &init, &ctx));
  rcl_node_t node = rcl_get_zero_initialized_node();
  rcl_node_options_t nopt = rcl_node_get_default_options();
  CHECK(rcl_node_init(&node, "native_pinger", "", &ctx, &nopt));

  rcl_publisher_options_t sensor = rcl_publisher_get_default_options();
  sensor.qos = rmw_qos_profile_sensor_data;
  rcl_publisher_t imu_pub = rcl_get_zero_initialized_publisher();
  CHECK(rcl_publisher_init(&imu_pub, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(sensor_msgs, msg, Imu), "imu", &sensor));
  rcl_publisher_t js_pub = rcl_get_zero_initialized_publisher();
  CHECK(rcl_publisher_init(&js_pub, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(sensor_msgs, msg, JointState), "joint_states",
                           &sensor));
  rcl_subscription_t eff_sub = rcl_get_zero_initialized_subscription();
  rcl_subscription_options_t sopt = rcl_subscription_get_default_options();
  sopt.qos = rmw_qos_profile_default;
  CHECK(rcl_subscription_init(&eff_sub, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(sensor_msgs, msg, JointState), "effort",
                              &sopt));

  /* rosidl's __init sets only the fields with a default value, and a double
   * sequence's __init does not zero its elements: zero them here, or the
   * messages carry whatever the stack and the heap held (the controller
   * then refuses them as non-physical rates). */
  sensor_msgs__msg__Imu imu;
  memset(&imu, 0, sizeof imu);
  sensor_msgs__msg__Imu__init(&imu);
  imu.orientation.w = 1.0;
  rosidl_runtime_c__String__assign(&imu.header.frame_id, "payload");
  sensor_msgs__msg__JointState js;
  sensor_msgs__msg__JointState__init(&js);
  static const char *joints[3] = {"azimuth_joint", "roll_joint", "pitch_joint"};
  rosidl_runtime_c__String__Sequence__init(&js.name, 3);
  for (int i = 0; i < 3; i++) rosidl_runtime_c__String__assign(&js.name.data[i], joints[i]);
  rosidl_runtime_c__double__Sequence__init(&js.position, 3);
  rosidl_runtime_c__double__Sequence__init(&js.velocity, 3);
  for (int i = 0; i < 3; i++) js.position.data[i] = js.velocity.data[i] = 0.0;
  sensor_msgs__msg__JointState eff;
  sensor_msgs__msg__JointState__init(&eff);

  /* The relay matched both ways. */
  int64_t give_up = now_ns() + 20000000000LL;
  for (;;) {
    size_t subs = 0, pubs = 0;
    CHECK(rcl_publisher_get_subscription_count(&imu_pub, &subs));
    CHECK(rcl_subscription_get_publisher_count(&eff_sub, &pubs));
    if (subs > 0 && pubs > 0) break;
    if (now_ns() > give_up) {
      fprintf(stderr, "native_pinger: no relay matched within 20 s (imu readers %zu, effort writers %zu)\n", subs,
              pubs);
      return 2;
    }
    struct timespec d = {0, 10000000};
    nanosleep(&d, NULL);
  }
  struct timespec settle = {0, 500000000};
  nanosleep(&settle, NULL);

  long total = warm + n;
  int64_t *stamp = calloc((size_t)total, sizeof(int64_t));
  double *rtt = malloc((size_t)total * sizeof(double));
  double *pub_us = malloc((size_t)total * sizeof(double));
  if (!stamp || !rtt || !pub_us) {
    fprintf(stderr, "native_pinger: out of memory\n");
    return 1;
  }
  for (long i = 0; i < total; i++) rtt[i] = -1.0;
  rcl_wait_set_t ws = rcl_get_zero_initialized_wait_set();
  CHECK(rcl_wait_set_init(&ws, 1, 0, 0, 0, 0, 0, &ctx, alloc));
  int64_t period = (int64_t)(1e9 / rate);
  int64_t next = now_ns() + period;
  long sent = 0, match_from = 0;
  int64_t end = INT64_MAX;
  for (;;) {
    int64_t t = now_ns();
    if (sent < total && t >= next) {
      js.header.stamp.sec = (int32_t)(t / 1000000000LL);
      js.header.stamp.nanosec = (uint32_t)(t % 1000000000LL);
      if (rcl_publish(&js_pub, &js, NULL) != RCL_RET_OK) rcl_reset_error();
      int64_t s = now_ns();
      imu.header.stamp.sec = (int32_t)(s / 1000000000LL);
      imu.header.stamp.nanosec = (uint32_t)(s % 1000000000LL);
      stamp[sent] = s;
      if (rcl_publish(&imu_pub, &imu, NULL) != RCL_RET_OK) rcl_reset_error();
      pub_us[sent] = (double)(now_ns() - s) / 1e3;
      sent++;
      next += period;
      if (sent == total) end = now_ns() + 500000000LL;
      continue;
    }
    if (t >= end) break;
    int64_t wait = (sent < total ? next : end) - t;
    CHECK(rcl_wait_set_clear(&ws));
    CHECK(rcl_wait_set_add_subscription(&ws, &eff_sub, NULL));
    rcl_ret_t w = rcl_wait(&ws, wait > 0 ? wait : 0);
    if (w != RCL_RET_OK) {
      if (w != RCL_RET_TIMEOUT) rcl_reset_error();
      continue;
    }
    if (!ws.subscriptions[0]) continue;
    rmw_message_info_t info;
    while (rcl_take(&eff_sub, &eff, &info, NULL) == RCL_RET_OK) {
      int64_t at = now_ns();
      int64_t s = (int64_t)eff.header.stamp.sec * 1000000000LL + eff.header.stamp.nanosec;
      /* Stamps rise: search from the oldest unanswered one. */
      for (long i = match_from; i < sent; i++) {
        if (stamp[i] == s) {
          if (rtt[i] < 0.0) rtt[i] = (double)(at - s) / 1e3;
          if (i == match_from) match_from = i + 1;
          break;
        }
        if (stamp[i] > s) break;
      }
    }
  }
  /* The timed samples only. */
  double *got = malloc((size_t)n * sizeof(double));
  double *pubs_sorted = malloc((size_t)n * sizeof(double));
  size_t m = 0;
  for (long i = warm; i < total; i++) {
    if (rtt[i] >= 0.0) got[m++] = rtt[i];
    pubs_sorted[i - warm] = pub_us[i];
  }
  if (out_path) {
    FILE *f = fopen(out_path, "w");
    if (!f) {
      fprintf(stderr, "native_pinger: cannot write %s\n", out_path);
      return 1;
    }
    for (long i = warm; i < total; i++) fprintf(f, "%.3f\n", rtt[i]);
    fclose(f);
  }
  qsort(got, m, sizeof(double), cmp_double);
  qsort(pubs_sorted, (size_t)n, sizeof(double), cmp_double);
  printf("{\"sent\": %ld, \"received\": %zu, \"p50_us\": %.3f, \"p99_us\": %.3f, \"max_us\": %.3f, "
         "\"publish_p50_us\": %.3f}\n",
         n, m, quantile(got, m, 0.5), quantile(got, m, 0.99), m ? got[m - 1] : -1.0,
         quantile(pubs_sorted, (size_t)n, 0.5));
  fflush(stdout);
  if (rcl_wait_set_fini(&ws) != RCL_RET_OK) rcl_reset_error();
  if (rcl_subscription_fini(&eff_sub, &node) != RCL_RET_OK) rcl_reset_error();
  if (rcl_publisher_fini(&js_pub, &node) != RCL_RET_OK) rcl_reset_error();
  if (rcl_publisher_fini(&imu_pub, &node) != RCL_RET_OK) rcl_reset_error();
  if (rcl_node_fini(&node) != RCL_RET_OK) rcl_reset_error();
  if (rcl_shutdown(&ctx) != RCL_RET_OK) rcl_reset_error();
  return 0;
}
