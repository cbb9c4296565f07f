//! FAPUs, the facial animation parameter units: distances on the neutral face divided by 1024
//! (IRISD, ES, ENS, MNS, MW) and the angle unit AU = 1e-5 rad. Owns the unit enum and the
//! conversion from FAP values to model units; measuring X0 on a mesh belongs to `face/`.

use thiserror::Error;

/// One of the six FAP units.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fapu {
    /// IRISD = IRISD0 / 1024, IRISD0 = 3.1.y - 3.3.y (iris diameter = eyelid gap at rest).
    Irisd,
    /// ES = ES0 / 1024, ES0 = 3.5.x - 3.6.x (pupil separation).
    Es,
    /// ENS = ENS0 / 1024, ENS0 = 3.5.y - 9.15.y (eye to bottom of nose).
    Ens,
    /// MNS = MNS0 / 1024, MNS0 = 9.15.y - 2.2.y (bottom of nose to inner upper lip).
    Mns,
    /// MW = MW0 / 1024, MW0 = 8.3.x - 8.4.x (outer lip corners).
    Mw,
    /// AU = 1e-5 rad.
    Au,
}

impl Fapu {
    /// Upper-case name as the standard writes it.
    pub fn name(self) -> &'static str {
        match self {
            Fapu::Irisd => "IRISD",
            Fapu::Es => "ES",
            Fapu::Ens => "ENS",
            Fapu::Mns => "MNS",
            Fapu::Mw => "MW",
            Fapu::Au => "AU",
        }
    }

    /// How the reference distance is defined on the neutral face.
    pub fn definition(self) -> &'static str {
        match self {
            Fapu::Irisd => "IRISD0 = 3.1.y - 3.3.y (upper to lower eyelid = iris diameter), / 1024",
            Fapu::Es => "ES0 = 3.5.x - 3.6.x (distance between pupil centres), / 1024",
            Fapu::Ens => "ENS0 = 3.5.y - 9.15.y (pupil height down to the bottom of the nose), / 1024",
            Fapu::Mns => "MNS0 = 9.15.y - 2.2.y (bottom of the nose down to the inner upper lip), / 1024",
            Fapu::Mw => "MW0 = 8.3.x - 8.4.x (outer lip corner to outer lip corner), / 1024",
            Fapu::Au => "AU = 1e-5 rad",
        }
    }
}

/// The angle unit in radians.
pub const AU_RAD: f32 = 1e-5;

/// Error for FAPU reference distances that cannot scale a face.
#[derive(Debug, Error, PartialEq)]
pub enum FapuError {
    /// A reference distance is zero, negative or not finite.
    #[error("FAPU reference distance {name} must be a positive finite number, got {value}")]
    NotPositive {
        /// Which distance.
        name: &'static str,
        /// Its value.
        value: f32,
    },
}

/// The five reference distances X0 of one neutral face, in model units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FapuDistances {
    /// IRISD0.
    pub irisd0: f32,
    /// ES0.
    pub es0: f32,
    /// ENS0.
    pub ens0: f32,
    /// MNS0.
    pub mns0: f32,
    /// MW0.
    pub mw0: f32,
}

impl FapuDistances {
    /// Checks every distance is positive and finite.
    pub fn new(irisd0: f32, es0: f32, ens0: f32, mns0: f32, mw0: f32) -> Result<Self, FapuError> {
        for (name, value) in [("IRISD0", irisd0), ("ES0", es0), ("ENS0", ens0), ("MNS0", mns0), ("MW0", mw0)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(FapuError::NotPositive { name, value });
            }
        }
        Ok(FapuDistances { irisd0, es0, ens0, mns0, mw0 })
    }

    /// Model units (or radians for AU) of one FAP unit: X0 / 1024, or 1e-5 rad.
    pub fn unit_value(&self, unit: Fapu) -> f32 {
        match unit {
            Fapu::Irisd => self.irisd0 / 1024.0,
            Fapu::Es => self.es0 / 1024.0,
            Fapu::Ens => self.ens0 / 1024.0,
            Fapu::Mns => self.mns0 / 1024.0,
            Fapu::Mw => self.mw0 / 1024.0,
            Fapu::Au => AU_RAD,
        }
    }

    /// Converts a FAP value to model units (distance FAPs) or radians (angle FAPs).
    pub fn to_model(&self, unit: Fapu, fap_value: f32) -> f32 {
        fap_value * self.unit_value(unit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_of_1024_moves_by_the_whole_reference_distance() {
        let d = FapuDistances::new(16.0, 69.0, 51.0, 30.0, 50.0).unwrap();
        assert_eq!(d.to_model(Fapu::Mns, 1024.0), 30.0);
        assert!((d.to_model(Fapu::Au, 100_000.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn zero_or_nan_distances_are_rejected() {
        assert!(matches!(
            FapuDistances::new(0.0, 1.0, 1.0, 1.0, 1.0),
            Err(FapuError::NotPositive { name: "IRISD0", .. })
        ));
        assert!(FapuDistances::new(1.0, 1.0, f32::NAN, 1.0, 1.0).is_err());
    }
}
