//! Final drive: a fixed ratio with a constant mechanical efficiency.

/// Final drive parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalDrive {
    /// Ratio, input over output speed.
    pub ratio: f64,
    /// Efficiency, 0..1, applied in the direction of power flow.
    pub efficiency: f64,
}

impl FinalDrive {
    /// Input torque for an output (wheel) torque, N·m: losses add to the input torque when
    /// driving and subtract from it when the wheels drive the powertrain.
    #[inline]
    pub fn input_torque(&self, output_torque_nm: f64) -> f64 {
        if output_torque_nm >= 0.0 {
            output_torque_nm / (self.ratio * self.efficiency)
        } else {
            output_torque_nm * self.efficiency / self.ratio
        }
    }

    /// Output torque for an input torque (inverse of [`FinalDrive::input_torque`]).
    #[inline]
    pub fn output_torque(&self, input_torque_nm: f64) -> f64 {
        if input_torque_nm >= 0.0 {
            input_torque_nm * self.ratio * self.efficiency
        } else {
            input_torque_nm * self.ratio / self.efficiency
        }
    }
}
