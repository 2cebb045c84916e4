//! Fast path: the unconstrained optimum of the MPC problem by a backward Riccati recursion on the
//! incremental model (eq 23), O(N). If it satisfies every row of the QP (with zero slacks) it is
//! the QP's optimum — the KKT conditions hold with all constraint multipliers zero except the
//! slacks' `s ≥ 0` rows, which take the slack weight — so the interior-point solve is skipped.
//! Otherwise the caller solves the full QP with Clarabel.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::config::MpcConfig;
use crate::problem::constraints::ConstraintSet;
use crate::problem::StepData;
use crate::reference::Reference;
use crate::stages::ltv::{LtvModel, NU};

/// Slack in the feasibility check: a row violated by less than this counts as satisfied.
const FEASIBILITY_TOL: f64 = 1e-9;

/// Buffers for the recursion and the rollout; allocation-free after construction.
#[derive(Debug, Clone)]
pub struct RiccatiPath {
    // Fixed by the config and the stage models.
    /// The horizon `N`.
    n: usize,
    /// `n_p`: the incremental state's length, `x_p` and the last input.
    np: usize,
    /// The robot state's length.
    nx: usize,
    /// Index of the pose `(x, y, θ)` in the state.
    pose_offset: usize,
    /// The output weights `Q_y` of the pose.
    qy: [f64; 3],
    /// The increment weights `R_Δu`.
    rdu: [f64; 2],

    // Scratch for one stage of the backward recursion.
    /// `n_p × n_p`, column-major: `M(k)` of eq (23).
    m: Vec<f64>,
    /// `n_p × 2`, column-major: `P(k)` of eq (23).
    p: Vec<f64>,
    /// `n_p × n_p`, column-major: the cost-to-go's Hessian `S`.
    s_mat: Vec<f64>,
    /// `n_p`: the cost-to-go's linear term `s`.
    s_vec: Vec<f64>,
    /// `n_p × n_p`, column-major: `S M`.
    sm: Vec<f64>,
    /// `n_p × n_p`, column-major: `Mᵀ S M`.
    mt_sm: Vec<f64>,
    /// `n_p`: `S c̃ + s`.
    sc: Vec<f64>,

    // The last solve's recursion and rollout.
    /// `N × (2 × n_p)`: each stage's gain `K_j`, column-major.
    gain: Vec<f64>,
    /// `N × 2`: each stage's offset `κ_j`.
    kappa: Vec<f64>,
    /// `(N + 1) × n_p`: the rolled-out states `z_j`.
    z: Vec<f64>,
    /// `N × 2`: the increments `Δu_j`.
    du: Vec<f64>,
}

impl RiccatiPath {
    /// Buffers for horizon `config.N` on the stage models' state.
    pub fn new(config: &MpcConfig, model: &LtvModel) -> Self {
        let (n, np) = (config.N, model.np());
        Self {
            n,
            np,
            nx: model.nx,
            pose_offset: model.pose_offset,
            qy: config.Qy,
            rdu: config.Rdu,
            m: vec![0.0; np * np],
            p: vec![0.0; np * NU],
            s_mat: vec![0.0; np * np],
            s_vec: vec![0.0; np],
            sm: vec![0.0; np * np],
            mt_sm: vec![0.0; np * np],
            sc: vec![0.0; np],
            gain: vec![0.0; n * NU * np],
            kappa: vec![0.0; n * NU],
            z: vec![0.0; (n + 1) * np],
            du: vec![0.0; n * NU],
        }
    }

    /// `M(k)`, `P(k)` of eq (23), column-major.
    fn load_stage(&mut self, model: &LtvModel, stage: usize) {
        let (np, nx) = (self.np, self.nx);
        let (a, b) = (model.a(stage), model.b(stage));
        self.m.fill(0.0);
        for c in 0..nx {
            self.m[c * np..c * np + nx].copy_from_slice(&a[c * nx..(c + 1) * nx]);
        }
        for i in 0..NU {
            let col = nx + i;
            self.m[col * np..col * np + nx].copy_from_slice(&b[i * nx..(i + 1) * nx]);
            self.m[col * np + col] = 1.0;
            self.p[i * np..i * np + nx].copy_from_slice(&b[i * nx..(i + 1) * nx]);
            self.p[i * np + nx..(i + 1) * np].fill(0.0);
            self.p[i * np + nx + i] = 1.0;
        }
    }

    /// Unconstrained optimum from `x_p(k) = xp0`; returns `Δu*(k)` when it satisfies every
    /// constraint of the QP, `None` when the QP must be solved.
    pub fn solve(&mut self, step: &StepData<'_>) -> Option<[f64; 2]> {
        let StepData { model, k, xp0, .. } = *step;
        let (n, np, nx, po) = (self.n, self.np, self.nx, self.pose_offset);
        // Terminal cost-to-go: zᵀ OᵀQy O z.
        self.s_mat.fill(0.0);
        self.s_vec.fill(0.0);
        for r in 0..3 {
            self.s_mat[(po + r) * np + po + r] = self.qy[r];
        }
        for j in (0..n).rev() {
            self.load_stage(model, k + j);
            // SM = S M, skipping M's structural zeros
            self.sm.fill(0.0);
            for col in 0..np {
                for q in 0..np {
                    let mv = self.m[col * np + q];
                    if mv != 0.0 {
                        for r in 0..np {
                            self.sm[col * np + r] += self.s_mat[q * np + r] * mv;
                        }
                    }
                }
            }
            // sc = S c̃ + s (c̃ = [c; 0])
            self.sc.copy_from_slice(&self.s_vec);
            for q in 0..nx {
                let cq = step.affine(j, q);
                if cq != 0.0 {
                    for r in 0..np {
                        self.sc[r] += self.s_mat[q * np + r] * cq;
                    }
                }
            }
            // H = R + Pᵀ S P, G = Pᵀ S M, g = Pᵀ sc
            let (mut h, mut g_lin) = ([[0.0; 2]; 2], [0.0; 2]);
            for i in 0..NU {
                let pi = &self.p[i * np..(i + 1) * np];
                for i2 in 0..NU {
                    let pi2 = &self.p[i2 * np..(i2 + 1) * np];
                    let mut v = 0.0;
                    for q in 0..np {
                        if pi2[q] != 0.0 {
                            let mut sp = 0.0;
                            for r in 0..np {
                                sp += pi[r] * self.s_mat[q * np + r];
                            }
                            v += sp * pi2[q];
                        }
                    }
                    h[i][i2] = v;
                }
                h[i][i] += self.rdu[i];
                g_lin[i] = pi.iter().zip(&self.sc).map(|(a, b)| a * b).sum();
            }
            let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
            if !(det.is_finite() && det > 0.0) {
                return None;
            }
            let hinv = [
                [h[1][1] / det, -h[0][1] / det],
                [-h[1][0] / det, h[0][0] / det],
            ];
            // K = H⁻¹ Pᵀ S M (2 × np), κ = H⁻¹ g
            let gain = &mut self.gain[j * NU * np..(j + 1) * NU * np];
            for col in 0..np {
                let smc = &self.sm[col * np..(col + 1) * np];
                let pg = [
                    self.p[..np]
                        .iter()
                        .zip(smc)
                        .map(|(a, b)| a * b)
                        .sum::<f64>(),
                    self.p[np..2 * np]
                        .iter()
                        .zip(smc)
                        .map(|(a, b)| a * b)
                        .sum::<f64>(),
                ];
                gain[col * NU] = hinv[0][0] * pg[0] + hinv[0][1] * pg[1];
                gain[col * NU + 1] = hinv[1][0] * pg[0] + hinv[1][1] * pg[1];
            }
            self.kappa[j * NU] = hinv[0][0] * g_lin[0] + hinv[0][1] * g_lin[1];
            self.kappa[j * NU + 1] = hinv[1][0] * g_lin[0] + hinv[1][1] * g_lin[1];
            if j == 0 {
                break;
            }
            // S ← OᵀQO + Mᵀ S M − (Pᵀ S M)ᵀ K ;  s ← Mᵀ sc − (Pᵀ S M)ᵀ κ
            self.mt_sm.fill(0.0);
            for col in 0..np {
                for r in 0..np {
                    let mut v = 0.0;
                    for q in 0..np {
                        let mv = self.m[r * np + q];
                        if mv != 0.0 {
                            v += mv * self.sm[col * np + q];
                        }
                    }
                    self.mt_sm[col * np + r] = v;
                }
            }
            let kap = [self.kappa[j * NU], self.kappa[j * NU + 1]];
            for r in 0..np {
                let smr = &self.sm[r * np..(r + 1) * np];
                let pg_r = [
                    self.p[..np]
                        .iter()
                        .zip(smr)
                        .map(|(a, b)| a * b)
                        .sum::<f64>(),
                    self.p[np..2 * np]
                        .iter()
                        .zip(smr)
                        .map(|(a, b)| a * b)
                        .sum::<f64>(),
                ];
                for col in 0..np {
                    let kc = [gain[col * NU], gain[col * NU + 1]];
                    self.s_mat[col * np + r] =
                        self.mt_sm[col * np + r] - pg_r[0] * kc[0] - pg_r[1] * kc[1];
                }
                let mut v = 0.0;
                for q in 0..np {
                    let mv = self.m[r * np + q];
                    if mv != 0.0 {
                        v += mv * self.sc[q];
                    }
                }
                self.s_vec[r] = v - pg_r[0] * kap[0] - pg_r[1] * kap[1];
            }
            for r in 0..3 {
                self.s_mat[(po + r) * np + po + r] += self.qy[r];
            }
            // rounding makes S drift from symmetric, and the drift grows along the horizon
            for col in 0..np {
                for r in 0..col {
                    let v = 0.5 * (self.s_mat[col * np + r] + self.s_mat[r * np + col]);
                    self.s_mat[col * np + r] = v;
                    self.s_mat[r * np + col] = v;
                }
            }
        }
        // Rollout: Δu_j = −K_j z_j − κ_j, z_{j+1} = M z_j + P Δu_j + c̃.
        self.z[..np].copy_from_slice(xp0);
        for j in 0..n {
            let (zs, znext) = self.z.split_at_mut((j + 1) * np);
            let zj = &zs[j * np..];
            let gain = &self.gain[j * NU * np..(j + 1) * NU * np];
            let mut du = [-self.kappa[j * NU], -self.kappa[j * NU + 1]];
            for (col, &zc) in zj.iter().enumerate() {
                du[0] -= gain[col * NU] * zc;
                du[1] -= gain[col * NU + 1] * zc;
            }
            if !(du[0].is_finite() && du[1].is_finite()) {
                return None;
            }
            self.du[j * NU..(j + 1) * NU].copy_from_slice(&du);
            let (a, b) = (model.a(k + j), model.b(k + j));
            let out = &mut znext[..np];
            for (r, o) in out[..nx].iter_mut().enumerate() {
                *o = step.affine(j, r);
            }
            for col in 0..nx {
                let zc = zj[col];
                if zc != 0.0 {
                    for r in 0..nx {
                        out[r] += a[col * nx + r] * zc;
                    }
                }
            }
            for i in 0..NU {
                let ui = zj[nx + i] + du[i];
                for r in 0..nx {
                    out[r] += b[i * nx + r] * ui;
                }
                out[nx + i] = ui;
            }
        }
        if self.feasible(step.constraints, step.reference, k) {
            Some([self.du[0], self.du[1]])
        } else {
            None
        }
    }

    /// Every row of the constraint set at the rollout, with zero slacks.
    fn feasible(&self, constraints: &ConstraintSet, reference: &Reference, k: usize) -> bool {
        let np = self.np;
        (0..constraints.len()).all(|r| {
            let j = constraints.stage(r);
            let du = if j < self.n {
                [self.du[j * NU], self.du[j * NU + 1]]
            } else {
                [0.0; 2]
            };
            let xp = &self.z[j * np..(j + 1) * np];
            constraints.violation(r, reference, k, xp, du) <= FEASIBILITY_TOL
        })
    }

    /// The whole unconstrained sequence `[Δu(k); …; Δu(k+N−1)]` of the last solve.
    pub fn increments(&self) -> &[f64] {
        &self.du
    }
}
