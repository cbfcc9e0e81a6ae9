//! What a front keeps (`DIR/front.json`): what was measured against which reference, and every setting with
//! its parameters, time, error, the other metrics, whether it is on the front and whether it is the shipped
//! default, so the report can be rebuilt from the file alone.

use super::pareto::pareto_front;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A measured front.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrontRecord {
    /// Which front: `trace`, `mesh`, `render` or `training`.
    pub front: String,
    /// What was measured: a config, a checkpoint, summaries.
    pub subject: String,
    /// The reference the error is measured against.
    pub reference: String,
    /// What the time is (e.g. the median seconds of a frame over 3 repeats).
    pub time: String,
    /// What the error is (the y axis).
    pub error: String,
    /// Whether the error axis is drawn on a log scale.
    pub log_error: bool,
    /// The processor it ran on.
    pub cpu: Option<String>,
    /// The parameter whose values are drawn as lines of their own (the training front's runs); without it the
    /// settings are drawn as points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<String>,
    /// Every setting, in the order measured.
    pub settings: Vec<Setting>,
}

/// One measured setting.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Setting {
    /// Its parameters, by name.
    pub params: BTreeMap<String, String>,
    /// Its time, seconds.
    pub seconds: f64,
    /// Its error.
    pub error: f64,
    /// Other measurements, by name.
    pub metrics: BTreeMap<String, f64>,
    /// On the Pareto front of time against error ([`pareto_front`]).
    pub on_front: bool,
    /// The shipped default.
    pub default: bool,
}

impl Setting {
    /// A measured setting (its front flag set later by [`FrontRecord::mark_front`]).
    pub fn new(params: &[(&str, String)], seconds: f64, error: f64, metrics: &[(&str, f64)], default: bool) -> Self {
        Setting {
            params: params.iter().map(|(k, v)| (k.to_string(), v.clone())).collect(),
            seconds,
            error,
            metrics: metrics.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            on_front: false,
            default,
        }
    }

    /// Its parameters as `k=v, ...`.
    pub fn label(&self) -> String {
        self.params.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(", ")
    }
}

impl FrontRecord {
    /// Sets every setting's `on_front` from the times and errors.
    pub fn mark_front(&mut self) {
        let points: Vec<(f64, f64)> = self.settings.iter().map(|s| (s.seconds, s.error)).collect();
        for (s, on) in self.settings.iter_mut().zip(pareto_front(&points)) {
            s.on_front = on;
        }
    }
}
