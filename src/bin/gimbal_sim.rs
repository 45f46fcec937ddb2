//! The `gimbal_sim` ROS 2 node. Usage: `gimbal_sim [--ros-args ...]`.

use std::process::ExitCode;

/// The system allocator, counting allocations when `GIMBAL_COUNT_ALLOCS=1`
/// (see `gimbal_runtime::alloc_count`).
#[global_allocator]
static ALLOCATOR: gimbal_runtime::alloc_count::Counting = gimbal_runtime::alloc_count::Counting;

fn main() -> ExitCode {
    match gimbal_ros::sim_node::run(std::env::args().skip(1).collect()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gimbal_sim: error: {e}");
            ExitCode::from(2)
        }
    }
}
