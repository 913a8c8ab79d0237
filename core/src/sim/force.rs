//! The family of force-sensor models: how a walker's foot loads the heel and toe sensors
//! ([`LoadProfile`], the walker's weight) and how the sensors and their divider behave
//! ([`ForceBehaviour`]). A stance detector is judged on every member of the family
//! ([`ForceModel::family`]), not on one model that happens to share its assumptions.

use serde::{Deserialize, Serialize};

/// How the weight moves over the sole during a stance phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LoadProfile {
    /// The first model of this simulator: both sensors well loaded through mid-stance (heel
    /// 0.6, toe 0.4 of the peak), the heel peaking at heel strike and the toe at push-off.
    #[default]
    Classic,
    /// Heel-to-toe roll with a mid-stance dip: the heel peaks at heel strike, the toe at
    /// push-off, and both sit near 10 % of their peak while the foot is flat (the weight is on
    /// the midfoot, between the sensors).
    HeelToeRoll,
    /// Flat-footed: both sensors loaded about equally from heel strike to heel-off, no peaks.
    FlatFoot,
    /// Forefoot striker: the toe loads from initial contact, the heel barely at all.
    Forefoot,
}

impl LoadProfile {
    /// Every profile.
    pub const ALL: [LoadProfile; 4] = [
        LoadProfile::Classic,
        LoadProfile::HeelToeRoll,
        LoadProfile::FlatFoot,
        LoadProfile::Forefoot,
    ];

    /// The name used in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            LoadProfile::Classic => "classic",
            LoadProfile::HeelToeRoll => "heel-toe-roll",
            LoadProfile::FlatFoot => "flat-foot",
            LoadProfile::Forefoot => "forefoot",
        }
    }

    /// The load levels (0..1 of a full stance load) of this profile.
    pub(crate) fn shape(self) -> LoadShape {
        match self {
            LoadProfile::Classic => LoadShape {
                heel_flat: 0.6,
                heel_peak: 1.0,
                toe_flat: 0.4,
                toe_peak: 1.0,
                toe_from_strike: false,
            },
            LoadProfile::HeelToeRoll => LoadShape {
                heel_flat: 0.1,
                heel_peak: 1.0,
                toe_flat: 0.12,
                toe_peak: 1.0,
                toe_from_strike: false,
            },
            LoadProfile::FlatFoot => LoadShape {
                heel_flat: 0.5,
                heel_peak: 0.55,
                toe_flat: 0.5,
                toe_peak: 0.6,
                toe_from_strike: true,
            },
            LoadProfile::Forefoot => LoadShape {
                heel_flat: 0.04,
                heel_peak: 0.06,
                toe_flat: 0.6,
                toe_peak: 1.0,
                toe_from_strike: true,
            },
        }
    }
}

/// Load levels of a profile, fractions of a full stance load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LoadShape {
    /// Heel load while the foot is flat (and standing).
    pub heel_flat: f64,
    /// Heel load at the heel-strike peak.
    pub heel_peak: f64,
    /// Toe load while the foot is flat (and standing).
    pub toe_flat: f64,
    /// Toe load at the push-off peak.
    pub toe_peak: f64,
    /// The toe loads from initial contact (else from foot flat).
    pub toe_from_strike: bool,
}

/// How the two sensors and their read-out behave.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ForceBehaviour {
    /// Both sensors as drawn (offset, span and noise of a Tekscan A201 behind a 10-bit ADC).
    #[default]
    Nominal,
    /// The heel reads 0.3x and the toe 3x the nominal span (the toe clips at full scale).
    GainSpread,
    /// A pull-up divider: force lowers the counts (unloaded = near full scale).
    Inverted,
    /// Both offsets drift up by 25 % of full scale over the first 10 minutes of the trip.
    OffsetDrift,
    /// The heel sensor is disconnected: it reads its unloaded level whatever the load.
    HeelDead,
    /// The toe sensor is stuck at 60 % of full scale from the start.
    ToeStuck,
    /// Both sensors saturate: 4x the span, clipped at full scale for most of the stance.
    Saturated,
    /// The unloaded level drifts with temperature: +-12 % of full scale over a 4-minute
    /// cycle, both sensors.
    Temperature,
}

impl ForceBehaviour {
    /// Every behaviour.
    pub const ALL: [ForceBehaviour; 8] = [
        ForceBehaviour::Nominal,
        ForceBehaviour::GainSpread,
        ForceBehaviour::Inverted,
        ForceBehaviour::OffsetDrift,
        ForceBehaviour::HeelDead,
        ForceBehaviour::ToeStuck,
        ForceBehaviour::Saturated,
        ForceBehaviour::Temperature,
    ];

    /// The name used in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            ForceBehaviour::Nominal => "nominal",
            ForceBehaviour::GainSpread => "gain-spread",
            ForceBehaviour::Inverted => "inverted",
            ForceBehaviour::OffsetDrift => "offset-drift",
            ForceBehaviour::HeelDead => "heel-dead",
            ForceBehaviour::ToeStuck => "toe-stuck",
            ForceBehaviour::Saturated => "saturated",
            ForceBehaviour::Temperature => "temperature",
        }
    }

    /// What this behaviour does to channel `ch` (0 heel, 1 toe).
    pub(crate) fn channel(self, ch: usize) -> ChannelBehaviour {
        let mut c = ChannelBehaviour::default();
        match self {
            ForceBehaviour::Nominal => {}
            ForceBehaviour::GainSpread => c.gain = if ch == 0 { 0.3 } else { 3.0 },
            ForceBehaviour::Inverted => c.inverted = true,
            ForceBehaviour::OffsetDrift => c.drift_full_scale_per_s = 0.25 / 600.0,
            ForceBehaviour::HeelDead => c.dead = ch == 0,
            ForceBehaviour::ToeStuck => c.stuck_full_scale = (ch == 1).then_some(0.6),
            ForceBehaviour::Saturated => c.gain = 4.0,
            ForceBehaviour::Temperature => {
                c.temperature_full_scale = 0.12;
                c.temperature_period_s = 240.0;
            }
        }
        c
    }
}

/// One channel's deviation from a nominal sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChannelBehaviour {
    /// Span multiplier.
    pub gain: f64,
    /// Force lowers the counts.
    pub inverted: bool,
    /// Offset drift, fraction of full scale per second (stops after 10 minutes).
    pub drift_full_scale_per_s: f64,
    /// Reads the unloaded level whatever the load.
    pub dead: bool,
    /// Reads this fraction of full scale whatever the load.
    pub stuck_full_scale: Option<f64>,
    /// Amplitude of the temperature cycle of the unloaded level, fraction of full scale.
    pub temperature_full_scale: f64,
    /// Period of the temperature cycle, s.
    pub temperature_period_s: f64,
}

impl Default for ChannelBehaviour {
    fn default() -> Self {
        ChannelBehaviour {
            gain: 1.0,
            inverted: false,
            drift_full_scale_per_s: 0.0,
            dead: false,
            stuck_full_scale: None,
            temperature_full_scale: 0.0,
            temperature_period_s: 1.0,
        }
    }
}

/// Longest time an offset drifts, s.
const DRIFT_FOR_S: f64 = 600.0;

impl ChannelBehaviour {
    /// Counts (before noise and rounding) of a sensor with `offset` and `span` counts and
    /// full scale `full`, under `load` (0..1) at time `t_s`.
    pub(crate) fn counts(&self, offset: f64, span: f64, full: f64, load: f64, t_s: f64) -> f64 {
        if let Some(f) = self.stuck_full_scale {
            return f * full;
        }
        let load = if self.dead { 0.0 } else { load.clamp(0.0, 1.0) };
        let drift = self.drift_full_scale_per_s * t_s.clamp(0.0, DRIFT_FOR_S) * full;
        let temp = self.temperature_full_scale
            * full
            * (std::f64::consts::TAU * t_s / self.temperature_period_s).sin();
        let v = (offset + drift + temp.max(-offset) + self.gain * span * load.powf(0.8))
            .clamp(0.0, full);
        if self.inverted {
            full - v
        } else {
            v
        }
    }
}

/// The force-sensor model of a simulated walk: load profile, walker weight and sensor
/// behaviour.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceModel {
    /// How the foot loads the sensors.
    pub profile: LoadProfile,
    /// The walker's weight as a multiplier of the loads (1 = the sensors' design load; a light
    /// walker 0.35, a heavy one 1.8, clipped at the sensor's full load).
    pub weight: f64,
    /// How the sensors behave.
    pub behaviour: ForceBehaviour,
}

impl Default for ForceModel {
    fn default() -> Self {
        ForceModel {
            profile: LoadProfile::Classic,
            weight: 1.0,
            behaviour: ForceBehaviour::Nominal,
        }
    }
}

/// A light walker's load multiplier.
pub const LIGHT_WALKER: f64 = 0.35;
/// A heavy walker's load multiplier.
pub const HEAVY_WALKER: f64 = 1.8;

impl ForceModel {
    /// The family `plasys eval` runs through: every load profile with nominal sensors, light
    /// and heavy walkers, and every sensor behaviour on the heel-to-toe roll (the profile that
    /// leaves the least margin), with a name for each.
    pub fn family() -> Vec<(String, ForceModel)> {
        let mut out = Vec::new();
        for p in LoadProfile::ALL {
            out.push((
                p.name().to_owned(),
                ForceModel {
                    profile: p,
                    ..ForceModel::default()
                },
            ));
        }
        for (name, w) in [("light", LIGHT_WALKER), ("heavy", HEAVY_WALKER)] {
            out.push((
                format!("heel-toe-roll {name}"),
                ForceModel {
                    profile: LoadProfile::HeelToeRoll,
                    weight: w,
                    behaviour: ForceBehaviour::Nominal,
                },
            ));
        }
        for b in ForceBehaviour::ALL.into_iter().skip(1) {
            out.push((
                format!("heel-toe-roll {}", b.name()),
                ForceModel {
                    profile: LoadProfile::HeelToeRoll,
                    weight: 1.0,
                    behaviour: b,
                },
            ));
        }
        out
    }

    /// The loads after the walker's weight.
    pub(crate) fn weighted(&self, load: f64) -> f64 {
        (load * self.weight).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn behaviours_do_what_they_say() {
        let (off, span, full) = (10.0, 700.0, 1023.0);
        let nominal = ForceBehaviour::Nominal.channel(0);
        assert_eq!(nominal.counts(off, span, full, 0.0, 0.0), off);
        let inv = ForceBehaviour::Inverted.channel(0);
        assert!(inv.counts(off, span, full, 1.0, 0.0) < inv.counts(off, span, full, 0.0, 0.0));
        let dead = ForceBehaviour::HeelDead.channel(0);
        assert_eq!(dead.counts(off, span, full, 1.0, 0.0), off);
        let stuck = ForceBehaviour::ToeStuck.channel(1);
        assert_eq!(stuck.counts(off, span, full, 0.0, 0.0), 0.6 * full);
        let sat = ForceBehaviour::Saturated.channel(0);
        assert_eq!(sat.counts(off, span, full, 0.5, 0.0), full);
        let drift = ForceBehaviour::OffsetDrift.channel(1);
        let d = drift.counts(off, span, full, 0.0, 600.0) - off;
        assert!((d - 0.25 * full).abs() < 1e-9, "{d}");
    }

    #[test]
    fn the_family_names_are_unique() {
        let f = ForceModel::family();
        let mut names: Vec<_> = f.iter().map(|(n, _)| n.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), f.len());
        assert!(f.len() >= 12);
    }
}
