//! The gimbal's physical parameters (`plant.*`).

use nalgebra::Vector3;

use gimbal_core::params::{ParamError, Rule};

/// Physical parameters of the gimbal. Joint-indexed arrays are in joint
/// order (azimuth, roll, pitch); inertias are the principal moments
/// (x, y, z) of each frame in its own axes.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantParams {
    /// J_A (x, y, z), kg·m².
    pub inertia_azimuth_kg_m2: [f64; 3],
    /// J_R (x, y, z), kg·m².
    pub inertia_roll_kg_m2: [f64; 3],
    /// J_E, pitch frame plus payload (x, y, z), kg·m².
    pub inertia_pitch_kg_m2: [f64; 3],
    /// Coulomb friction T_f0 per joint, N·m.
    pub coulomb_friction_nm: [f64; 3],
    /// Viscous friction K_f per joint, N·m·s/rad.
    pub viscous_friction_nm_s_per_rad: [f64; 3],
    /// Motor torque limit per joint (drive torque clamped to ±limit), N·m.
    pub torque_limit_nm: [f64; 3],
    /// Rate scale of the smoothed sign in Coulomb friction, tanh(θ̇/scale), rad/s.
    pub friction_smoothing_rad_s: f64,
    /// Joint angles at t = 0, where the payload starts inertially still, rad.
    pub initial_joint_angles_rad: [f64; 3],
    /// Mass of each frame (azimuth, roll, pitch frame + payload), kg.
    pub mass_kg: [f64; 3],
    /// Centre of mass of each frame from the rotation point, in its own axes, rows azimuth, roll, pitch, m.
    pub cg_offset_m: [f64; 9],
    /// Lower joint end stop, rad.
    pub joint_lower_rad: [f64; 3],
    /// Upper joint end stop, rad.
    pub joint_upper_rad: [f64; 3],
    /// Stiffness of the end stops (a spring beyond the stop), N·m/rad.
    pub end_stop_stiffness_nm_per_rad: f64,
    /// Damping of the end stops while in contact, N·m·s/rad.
    pub end_stop_damping_nm_s_per_rad: f64,
}

/// An end-stop bound this far out (or farther), rad, counts as no stop.
pub const NO_STOP_RAD: f64 = 1e6;

gimbal_core::param_table! {
    PlantParams {
        inertia_azimuth_kg_m2 = [0.020, 0.022, 0.018] => (
            "plant.inertia_azimuth_kg_m2", "kg·m²", Rule::Positive, "azimuth frame principal inertia (x, y, z)"
        ),
        inertia_roll_kg_m2 = [0.012, 0.010, 0.014] => (
            "plant.inertia_roll_kg_m2", "kg·m²", Rule::Positive, "roll frame principal inertia (x, y, z)"
        ),
        inertia_pitch_kg_m2 = [0.020, 0.016, 0.022] => (
            "plant.inertia_pitch_kg_m2", "kg·m²", Rule::Positive,
            "pitch frame + payload principal inertia (x, y, z)"
        ),
        coulomb_friction_nm = [0.05, 0.04, 0.03] => (
            "plant.coulomb_friction_nm", "N·m", Rule::NonNegative,
            "Coulomb friction per joint (azimuth, roll, pitch)"
        ),
        viscous_friction_nm_s_per_rad = [0.03, 0.02, 0.02] => (
            "plant.viscous_friction_nm_s_per_rad", "N·m·s/rad", Rule::NonNegative,
            "viscous friction per joint (azimuth, roll, pitch)"
        ),
        torque_limit_nm = [1.0, 1.0, 1.0] => (
            "plant.torque_limit_nm", "N·m", Rule::Positive,
            "motor torque limit per joint (azimuth, roll, pitch): drive torque clamped to ±limit"
        ),
        friction_smoothing_rad_s = 1e-3 => (
            "plant.friction_smoothing_rad_s", "rad/s", Rule::Positive,
            "rate scale of the smoothed Coulomb sign, tanh(rate/scale)"
        ),
        initial_joint_angles_rad = [0.0; 3] => (
            "plant.initial_joint_angles_rad", "rad", Rule::Finite,
            "joint angles at t = 0 (azimuth, roll, pitch), within the end stops, |roll| < 90°; the payload starts inertially still (applies from the next run)"
        ),
        // Only mass · cg_offset matters (gravity torque, parallel-axis
        // inertia); 0 is a balanced gimbal, without gravity torque.
        mass_kg = [0.0; 3] => (
            "plant.mass_kg", "kg", Rule::NonNegative,
            "mass per frame (azimuth, roll, pitch + payload); with plant.cg_offset_m: gravity torque"
        ),
        cg_offset_m = [0.0; 9] => (
            "plant.cg_offset_m", "m", Rule::Finite,
            "centre of mass from the common rotation point, 9 values: rows azimuth, roll, pitch, each (x, y, z) in that frame's axes"
        ),
        joint_lower_rad = [-1e9; 3] => (
            "plant.joint_lower_rad", "rad", Rule::Finite, "lower joint end stop (azimuth, roll, pitch); -1e9: none"
        ),
        joint_upper_rad = [1e9; 3] => (
            "plant.joint_upper_rad", "rad", Rule::Finite,
            "upper joint end stop (azimuth, roll, pitch), above the lower one; 1e9: none"
        ),
        end_stop_stiffness_nm_per_rad = 1000.0 => (
            "plant.end_stop_stiffness_nm_per_rad", "N·m/rad", Rule::NonNegative,
            "end stop stiffness beyond a stop (must be resolved by the physics step)"
        ),
        end_stop_damping_nm_s_per_rad = 5.0 => (
            "plant.end_stop_damping_nm_s_per_rad", "N·m·s/rad", Rule::NonNegative,
            "end stop damping in contact (must be resolved by the physics step)"
        ),
    }
    check = PlantParams::check_rules;
}

impl PlantParams {
    /// The same plant with friction removed (for conservation checks).
    #[must_use]
    pub fn frictionless(mut self) -> Self {
        self.coulomb_friction_nm = [0.0; 3];
        self.viscous_friction_nm_s_per_rad = [0.0; 3];
        self
    }

    /// Whether any end stop is configured (a bound within ±[`NO_STOP_RAD`]).
    #[must_use]
    pub fn has_end_stops(&self) -> bool {
        self.joint_lower_rad.iter().chain(&self.joint_upper_rad).any(|x| x.abs() < NO_STOP_RAD)
    }

    /// The centre-of-mass offset of frame `k` (0 azimuth, 1 roll, 2 pitch), m.
    #[must_use]
    pub fn cg_offset(&self, k: usize) -> Vector3<f64> {
        Vector3::new(self.cg_offset_m[3 * k], self.cg_offset_m[3 * k + 1], self.cg_offset_m[3 * k + 2])
    }

    fn check_rules(&self) -> Result<(), ParamError> {
        const LOWER: &str = "plant.joint_lower_rad";
        const UPPER: &str = "plant.joint_upper_rad";
        const INITIAL: &str = "plant.initial_joint_angles_rad";
        for i in 0..3 {
            let (lo, hi, q0) = (self.joint_lower_rad[i], self.joint_upper_rad[i], self.initial_joint_angles_rad[i]);
            if hi <= lo {
                return Err(ParamError::invalid(
                    &format!("{UPPER}[{i}]"),
                    hi,
                    format!("must be > {LOWER}[{i}] = {lo}"),
                ));
            }
            if !(lo..=hi).contains(&q0) {
                return Err(ParamError::invalid(
                    &format!("{INITIAL}[{i}]"),
                    q0,
                    format!("must lie within the end stops [{lo}, {hi}]"),
                ));
            }
        }
        let roll = self.initial_joint_angles_rad[1];
        if roll.cos().abs() < 1e-3 {
            return Err(ParamError::invalid(
                &format!("{INITIAL}[1]"),
                roll,
                "roll at ±90° is gimbal lock: the payload cannot start inertially still",
            ));
        }
        Ok(())
    }
}
