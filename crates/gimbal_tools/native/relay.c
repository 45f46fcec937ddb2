/* The native ROS 2 relay of gimbal_bench's latency phase: a C node on rcl
 * with Fast DDS (the wheels' rmw_fastrtps_cpp), doing what an rclcpp node
 * relaying IMU to effort would: subscribes `imu` with the sensor QoS (best
 * effort, keep last 5), publishes `effort` (sensor_msgs/JointState,
 * reliable, keep last 10) with the IMU's stamp copied, and waits on an
 * rcl_wait_set as rclcpp's executor does. Runs until SIGINT/SIGTERM.
 *
 *   gimbal_native_relay            (ROS_DOMAIN_ID from the environment)
 */
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <stdlib.h>

#include <rcl/error_handling.h>
#include <rcl/rcl.h>
#include <rmw/qos_profiles.h>
#include <rosidl_runtime_c/primitives_sequence_functions.h>
#include <rosidl_runtime_c/string_functions.h>
#include <sensor_msgs/msg/imu.h>
#include <sensor_msgs/msg/joint_state.h>

static volatile sig_atomic_t stop = 0;
static void on_signal(int s) { (void)s; stop = 1; }

#define CHECK(x)                                                              \
  do {                                                                        \
    rcl_ret_t r_ = (x);                                                       \
    if (r_ != RCL_RET_OK) {                                                   \
      fprintf(stderr, "native_relay: %s failed (%d): %s\n", #x, (int)r_,      \
              rcl_get_error_string().str);                                    \
      return 1;                                                               \
    }                                                                         \
  } while (0)

int main(int argc, char **argv) {
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  rcl_allocator_t alloc = rcl_get_default_allocator();
  rcl_init_options_t init = rcl_get_zero_initialized_init_options();
  CHECK(rcl_init_options_init(&init, alloc));
  rcl_context_t ctx = rcl_get_zero_initialized_context();
  CHECK(rcl_init(argc, (const char *const *)argv, &init, &ctx));
  rcl_node_t node = rcl_get_zero_initialized_node();
  rcl_node_options_t nopt = rcl_node_get_default_options();
  CHECK(rcl_node_init(&node, "native_relay", "", &ctx, &nopt));

  rcl_subscription_t sub = rcl_get_zero_initialized_subscription();
  rcl_subscription_options_t sopt = rcl_subscription_get_default_options();
  sopt.qos = rmw_qos_profile_sensor_data;
  CHECK(rcl_subscription_init(&sub, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(sensor_msgs, msg, Imu), "imu", &sopt));
  rcl_publisher_t pub = rcl_get_zero_initialized_publisher();
  rcl_publisher_options_t popt = rcl_publisher_get_default_options();
  popt.qos = rmw_qos_profile_default; /* reliable, keep last 10, volatile */
  CHECK(rcl_publisher_init(&pub, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(sensor_msgs, msg, JointState), "effort", &popt));

  sensor_msgs__msg__Imu imu;
  memset(&imu, 0, sizeof imu);
  sensor_msgs__msg__Imu__init(&imu);
  sensor_msgs__msg__JointState eff;
  sensor_msgs__msg__JointState__init(&eff);
  static const char *joints[3] = {"azimuth_joint", "roll_joint", "pitch_joint"};
  rosidl_runtime_c__String__Sequence__init(&eff.name, 3);
  for (int i = 0; i < 3; i++) rosidl_runtime_c__String__assign(&eff.name.data[i], joints[i]);
  rosidl_runtime_c__double__Sequence__init(&eff.effort, 3);
  /* A double sequence's __init does not zero its elements. */
  for (int i = 0; i < 3; i++) eff.effort.data[i] = 0.0;

  rcl_wait_set_t ws = rcl_get_zero_initialized_wait_set();
  CHECK(rcl_wait_set_init(&ws, 1, 0, 0, 0, 0, 0, &ctx, alloc));
  unsigned long relayed = 0;
  while (!stop) {
    CHECK(rcl_wait_set_clear(&ws));
    CHECK(rcl_wait_set_add_subscription(&ws, &sub, NULL));
    rcl_ret_t w = rcl_wait(&ws, RCL_MS_TO_NS(200));
    if (w == RCL_RET_TIMEOUT) continue;
    if (w != RCL_RET_OK) {
      rcl_reset_error();
      continue;
    }
    if (!ws.subscriptions[0]) continue;
    rmw_message_info_t info;
    while (rcl_take(&sub, &imu, &info, NULL) == RCL_RET_OK) {
      eff.header.stamp = imu.header.stamp;
      if (rcl_publish(&pub, &eff, NULL) != RCL_RET_OK) rcl_reset_error();
      relayed++;
    }
  }
  fprintf(stderr, "native_relay: %lu samples relayed\n", relayed);
  sensor_msgs__msg__Imu__fini(&imu);
  sensor_msgs__msg__JointState__fini(&eff);
  if (rcl_wait_set_fini(&ws) != RCL_RET_OK) rcl_reset_error();
  if (rcl_publisher_fini(&pub, &node) != RCL_RET_OK) rcl_reset_error();
  if (rcl_subscription_fini(&sub, &node) != RCL_RET_OK) rcl_reset_error();
  if (rcl_node_fini(&node) != RCL_RET_OK) rcl_reset_error();
  if (rcl_shutdown(&ctx) != RCL_RET_OK) rcl_reset_error();
  if (rcl_context_fini(&ctx) != RCL_RET_OK) rcl_reset_error();
  return 0;
}
