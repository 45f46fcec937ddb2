//! Who may command the gimbal: the primary and secondary control of
//! MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE.

/// A MAVLink component: (system id, component id); (0, 0) is nobody.
pub type Component = (u8, u8);

/// The primary and secondary control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Control {
    /// Commands are taken from this component only.
    pub primary: Component,
    /// Listed in GIMBAL_MANAGER_STATUS; its commands are refused while a
    /// primary holds control.
    pub secondary: Component,
}

/// A CONFIGURE field pair that cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct ConfigureError {
    /// The command parameter (`param1` … `param4`).
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// Why.
    pub reason: &'static str,
}

impl Control {
    /// Whether `from` may command: it is the primary, or nobody is (then it
    /// takes primary control, as a ground station does that sends a command
    /// to a manager nobody configured).
    pub fn admit(&mut self, from: Component) -> bool {
        if self.primary == (0, 0) && from != (0, 0) {
            self.primary = from;
            log::info!("gimbal manager: primary control taken by {}/{}", from.0, from.1);
            return true;
        }
        self.primary == from
    }

    /// MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE from `from`: `params` are
    /// param1..param4 (primary sysid, compid, secondary sysid, compid). A
    /// system id of −1 leaves the pair as it is, −2 sets the sender, −3
    /// releases it if the sender holds it; 0 is nobody, 1..255 a component
    /// (its compid then 0..255). Nothing changes unless both pairs apply.
    ///
    /// # Errors
    /// The first parameter out of range, or not an integer.
    pub fn configure(&mut self, from: Component, params: [f64; 4]) -> Result<(), ConfigureError> {
        let pair = |current: Component, sys: f64, comp: f64, fs: &'static str, fc: &'static str| {
            let err = |field, value, reason| Err(ConfigureError { field, value, reason });
            if !sys.is_finite() || sys.fract() != 0.0 {
                return err(fs, sys, "must be an integer");
            }
            match sys as i64 {
                -1 => Ok(current),
                -2 => Ok(from),
                -3 => Ok(if current == from { (0, 0) } else { current }),
                0 => Ok((0, 0)),
                s @ 1..=255 => {
                    if !comp.is_finite() || comp.fract() != 0.0 || !(0.0..=255.0).contains(&comp) {
                        return err(fc, comp, "must be a component id 0..255");
                    }
                    Ok((s as u8, comp as u8))
                }
                _ => err(fs, sys, "must be -3, -2, -1 or a system id 0..255"),
            }
        };
        let primary = pair(self.primary, params[0], params[1], "param1", "param2")?;
        let secondary = pair(self.secondary, params[2], params[3], "param3", "param4")?;
        if (primary, secondary) != (self.primary, self.secondary) {
            log::info!(
                "gimbal manager: primary control {}/{}, secondary {}/{} (configured by {}/{})",
                primary.0,
                primary.1,
                secondary.0,
                secondary.1,
                from.0,
                from.1
            );
        }
        self.primary = primary;
        self.secondary = secondary;
        Ok(())
    }
}
