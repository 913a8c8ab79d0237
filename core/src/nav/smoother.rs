//! Rauch-Tung-Striebel smoother over a finished trip (`--method ekf-smoothed`), in error-state
//! form: the forward filter logs, per sample, the prior (after propagation) and the posterior
//! (after the stance updates) with their covariances and the transition; the backward pass
//! computes `C_k = P+_k F_{k+1}^T (P-_{k+1})^-1` and
//! `x^s_k = x+_k (+) C_k (x^s_{k+1} (-) x-_{k+1})`, where (+)/(-) inject/extract an error state
//! (position, velocity, navigation-frame attitude error, biases).
//!
//! Memory: about 2.2 KB per sample (upper triangles of two 15x15 covariances in f64), so a trip
//! is limited to [`MAX_SMOOTHED_SAMPLES`] samples.

use super::ekf::{Cov, ErrState, NominalState, Transition, ATT, BA, BG, N, POS, VEL};
use nalgebra::{UnitQuaternion, Vector3};

/// Longest trip the smoother accepts, samples (about 400 MB of log).
pub const MAX_SMOOTHED_SAMPLES: usize = 200_000;

const TRI: usize = N * (N + 1) / 2;

fn pack(p: &Cov) -> Box<[f64; TRI]> {
    let mut out = Box::new([0.0; TRI]);
    let mut k = 0;
    for i in 0..N {
        for j in i..N {
            out[k] = p[(i, j)];
            k += 1;
        }
    }
    out
}

fn unpack(t: &[f64; TRI]) -> Cov {
    let mut p = Cov::zeros();
    let mut k = 0;
    for i in 0..N {
        for j in i..N {
            p[(i, j)] = t[k];
            p[(j, i)] = t[k];
            k += 1;
        }
    }
    p
}

/// One logged filter step.
#[derive(Clone, Debug)]
struct Step {
    prior: NominalState,
    p_prior: Box<[f64; TRI]>,
    tr: Transition,
    post: NominalState,
    p_post: Option<Box<[f64; TRI]>>,
    /// The chain is broken before this step (a gap: the state was held and reset).
    brk: bool,
}

/// The forward log.
#[derive(Clone, Debug, Default)]
pub struct SmootherLog {
    steps: Vec<Step>,
    next_brk: bool,
}

/// `a (-) b` as an error state.
fn diff(a: &NominalState, b: &NominalState) -> ErrState {
    let mut d = ErrState::zeros();
    d.fixed_rows_mut::<3>(POS).copy_from(&(a.pos_m - b.pos_m));
    d.fixed_rows_mut::<3>(VEL)
        .copy_from(&(a.vel_m_s - b.vel_m_s));
    let dq: UnitQuaternion<f64> = a.att * b.att.inverse();
    d.fixed_rows_mut::<3>(ATT).copy_from(&dq.scaled_axis());
    d.fixed_rows_mut::<3>(BA)
        .copy_from(&(a.accel_bias_mps2 - b.accel_bias_mps2));
    d.fixed_rows_mut::<3>(BG)
        .copy_from(&(a.gyro_bias_rad_s - b.gyro_bias_rad_s));
    d
}

fn inject(x: &NominalState, dx: &ErrState) -> NominalState {
    let dth: Vector3<f64> = dx.fixed_rows::<3>(ATT).into_owned();
    NominalState {
        pos_m: x.pos_m + dx.fixed_rows::<3>(POS),
        vel_m_s: x.vel_m_s + dx.fixed_rows::<3>(VEL),
        att: UnitQuaternion::from_scaled_axis(dth) * x.att,
        accel_bias_mps2: x.accel_bias_mps2 + dx.fixed_rows::<3>(BA),
        gyro_bias_rad_s: x.gyro_bias_rad_s + dx.fixed_rows::<3>(BG),
    }
}

impl SmootherLog {
    /// Number of logged steps.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// True when nothing is logged.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// True when the log is full.
    pub fn is_full(&self) -> bool {
        self.steps.len() >= MAX_SMOOTHED_SAMPLES
    }

    /// The next step starts a new chain (after a gap).
    pub fn mark_break(&mut self) {
        self.next_brk = true;
    }

    /// Logs the prior of a new step (after propagation).
    pub fn push_prior(&mut self, x: &NominalState, p: &Cov, tr: Transition) {
        let brk = std::mem::take(&mut self.next_brk) || self.steps.is_empty();
        self.steps.push(Step {
            prior: *x,
            p_prior: pack(p),
            tr,
            post: *x,
            p_post: None,
            brk,
        });
    }

    /// Logs the posterior of the last step (after its updates).
    pub fn set_posterior(&mut self, x: &NominalState, p: &Cov) {
        if let Some(s) = self.steps.last_mut() {
            s.post = *x;
            s.p_post = Some(pack(p));
        }
    }

    /// The backward pass: smoothed states and covariances, one per logged step. A step whose
    /// gain cannot be computed (singular prior covariance) keeps its filtered state.
    pub fn smooth(&self) -> Vec<(NominalState, Cov)> {
        let n = self.steps.len();
        let mut out: Vec<(NominalState, Cov)> = Vec::with_capacity(n);
        if n == 0 {
            return out;
        }
        let post_p = |s: &Step| unpack(s.p_post.as_deref().unwrap_or(&s.p_prior));
        out.resize(n, (self.steps[n - 1].post, post_p(&self.steps[n - 1])));
        let reg = Cov::identity() * 1e-12;
        for k in (0..n - 1).rev() {
            let cur = &self.steps[k];
            let next = &self.steps[k + 1];
            let pk = post_p(cur);
            if next.brk {
                out[k] = (cur.post, pk);
                continue;
            }
            let p_next_prior = unpack(&next.p_prior) + reg;
            // C = P+_k F^T (P-_{k+1})^-1  =>  C^T = (P-_{k+1})^-1 F P+_k  (both symmetric).
            let fp = next.tr.apply_left::<N>(&pk);
            let Some(chol) = p_next_prior.cholesky() else {
                out[k] = (cur.post, pk);
                continue;
            };
            let ct = chol.solve(&fp);
            let c = ct.transpose();
            let (xs_next, ps_next) = &out[k + 1];
            let d = diff(xs_next, &next.prior);
            let dx = c * d;
            if !dx.iter().all(|v| v.is_finite()) {
                out[k] = (cur.post, pk);
                continue;
            }
            let ps = pk + c * (ps_next - unpack(&next.p_prior)) * c.transpose();
            out[k] = (inject(&cur.post, &dx), (ps + ps.transpose()) * 0.5);
        }
        out
    }
}
