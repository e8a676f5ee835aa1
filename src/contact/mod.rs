//! The contact law, once: a pure function from overlap, relative velocity and
//! stored tangential spring to force and new spring (spec section 2, paper
//! Eqs. 1-3). The scalar pair and wall kernels (`forces::kernel`) call it;
//! the AVX-512 kernels (`forces::avx512`) repeat it lane by lane with the
//! same bits. The diagnostics do not call it: they read the forces it gave.
//!
//! Normal: F_n = k_n delta + beta_n v_n along the normal, repulsive only (a
//! pair that would pull gets F_n = 0), unless `ContactParams::pulls` lets
//! the dashpot pull (`material.dashpot_pulls`, a what-if of the paper's
//! Eq. 1 taken literally). Tangential: incremental spring k_t with damping
//! beta_t, Coulomb limit |F_t| <= mu max(F_n, 0); the stored spring is
//! turned into the current tangent plane each step and dropped when the
//! contact opens. At gross slip F_t is scaled onto the limit and the spring
//! set so that spring plus dashpot give it, k_t xi = -(F_t + beta_t v_t):
//! the spring force alone is not on the limit, and where the dashpot alone
//! exceeds it the spring points against the slip (what that means for the
//! stored energy: `diagnostics::Diagnostics::elastic_tangential`).
//!
//! Hertzian (`ContactParams::hertz`, `material.contact_law: hertzian`):
//! every term above, both springs and both dashpots, is multiplied by
//! sqrt(delta / d) (Silbert et al. 2001, the law of Rycroft et al.'s
//! pebble-bed studies): F_n = sqrt(delta / d) (k_n delta + beta_n v_n), and
//! the same factor on k_t and beta_t. k_n is then the stiffness at an
//! overlap of one diameter; the normal spring stores 2/5 k_n sqrt(delta / d)
//! delta^2 and a collision's restitution depends on the impact speed.

pub mod analytic;

use crate::math::{Real, Vec3};

/// Damping ratio that gives restitution `e` for a linear spring-dashpot:
/// gamma = -ln e / sqrt(pi^2 + ln^2 e).
pub fn damping_ratio(e: Real) -> Real {
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// k_t / k_n of the spec's default law, 2 (1 - nu) / (2 - nu) (Poisson
/// ratio nu): the ratio of a Mindlin contact's tangential to normal
/// stiffness at the start of loading.
pub fn tangential_ratio(poisson: Real) -> Real {
    2.0 * (1.0 - poisson) / (2.0 - poisson)
}

/// Where the normal dashpot's coefficient beta_n comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// From a restitution e on each contact's effective mass:
    /// beta_n = 2 gamma sqrt(m_eff k_n) (the spec's law): every binary
    /// collision comes out with e, whatever the masses.
    Restitution(Real),
    /// One coefficient eta, N s/m, for every contact (the paper's Eq. 1
    /// read with one beta_n): a wall contact (m_eff = m) is then damped
    /// less than a pair (m / 2), by a damping ratio sqrt(2) smaller.
    Coefficient(Real),
    /// A rate gamma_n, 1/s, per unit effective mass: beta_n = gamma_n m_eff
    /// (Silbert et al.'s and Rycroft et al.'s gamma_n): a wall contact gets
    /// twice a pair's coefficient, a damping ratio sqrt(2) larger.
    Rate(Real),
}

/// Parameters of one kind of contact (particle-particle or particle-wall),
/// derived once from the input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Normal stiffness, N/m.
    pub kn: Real,
    /// Normal damping coefficient, N s/m.
    pub beta_n: Real,
    /// Tangential stiffness, N/m.
    pub kt: Real,
    /// Tangential damping coefficient, N s/m.
    pub beta_t: Real,
    /// Friction coefficient.
    pub mu: Real,
    /// Effective mass m_i m_j / (m_i + m_j), kg (m for a wall).
    pub m_eff: Real,
    /// The normal dashpot may pull: F_n = k_n delta + beta_n v_n also when
    /// negative, so a contact ends at zero overlap instead of zero force.
    /// false: the spec's law (never attractive).
    pub pulls: bool,
    /// Some(1 / d): the Hertzian law, every coefficient times
    /// sqrt(delta / d) (d the particle diameter). None: Hookean.
    pub hertz: Option<Real>,
}

impl ContactParams {
    /// The spec's law: damping from restitution, beta = 2 gamma sqrt(m_eff k)
    /// for both the normal and the tangential spring;
    /// k_t = 2 (1 - nu) / (2 - nu) k_n; never attractive.
    pub fn new(kn: Real, restitution: Real, poisson: Real, mu: Real, m_eff: Real) -> Self {
        Self::with(
            kn,
            tangential_ratio(poisson),
            Damping::Restitution(restitution),
            mu,
            m_eff,
            false,
        )
    }

    /// Any of the law's variants: k_t = `kt_ratio` k_n; beta_n from
    /// `damping`; beta_t with the normal dashpot's damping ratio on k_t,
    /// beta_t = beta_n sqrt(k_t / k_n) (with a restitution that is
    /// 2 gamma sqrt(m_eff k_t), as in [`ContactParams::new`], the same bits);
    /// `pulls` as the field.
    pub fn with(
        kn: Real,
        kt_ratio: Real,
        damping: Damping,
        mu: Real,
        m_eff: Real,
        pulls: bool,
    ) -> Self {
        let kt = kt_ratio * kn;
        let (beta_n, beta_t) = match damping {
            Damping::Restitution(e) => {
                let gamma = damping_ratio(e);
                (
                    2.0 * gamma * (m_eff * kn).sqrt(),
                    2.0 * gamma * (m_eff * kt).sqrt(),
                )
            }
            Damping::Coefficient(eta) => (eta, eta * (kt / kn).sqrt()),
            Damping::Rate(gamma) => {
                let beta = gamma * m_eff;
                (beta, beta * (kt / kn).sqrt())
            }
        };
        ContactParams {
            kn,
            beta_n,
            kt,
            beta_t,
            mu,
            m_eff,
            pulls,
            hertz: None,
        }
    }

    /// The same law with beta_t = `ratio` beta_n in place of the normal's
    /// damping ratio on k_t (`material.tangential_damping_ratio`; 1 gives
    /// Silbert et al.'s gamma_t = gamma_n).
    pub fn with_tangential_damping(self, ratio: Real) -> Self {
        ContactParams {
            beta_t: ratio * self.beta_n,
            ..self
        }
    }

    /// The same coefficients in the Hertzian law of particles of diameter
    /// `diameter`: each times sqrt(delta / d) at overlap delta.
    pub fn hertzian(self, diameter: Real) -> Self {
        ContactParams {
            hertz: Some(1.0 / diameter),
            ..self
        }
    }

    /// The coefficients that act at overlap `delta`: these, or, Hertzian,
    /// each times sqrt(delta / d). (k_n, beta_n, k_t, beta_t).
    #[inline(always)]
    pub fn at(&self, delta: Real) -> (Real, Real, Real, Real) {
        match self.hertz {
            None => (self.kn, self.beta_n, self.kt, self.beta_t),
            Some(inv_d) => {
                let h = (delta * inv_d).sqrt();
                (self.kn * h, self.beta_n * h, self.kt * h, self.beta_t * h)
            }
        }
    }

    /// The normal spring's stored energy at overlap `delta`, J: 1/2 k_n
    /// delta^2, or, Hertzian, 2/5 k_n sqrt(delta / d) delta^2.
    pub fn normal_energy(&self, delta: Real) -> Real {
        let (kn, ..) = self.at(delta);
        match self.hertz {
            None => 0.5 * kn * delta * delta,
            Some(_) => 0.4 * kn * delta * delta,
        }
    }

    /// Damping ratio of the normal oscillation, beta_n / (2 sqrt(m_eff k_n))
    /// (Hertzian: of the coefficients as given, those at delta = d).
    pub fn damping_ratio(&self) -> Real {
        self.beta_n / (2.0 * (self.m_eff * self.kn).sqrt())
    }

    /// Duration of an unclamped binary collision, pi / omega_d, s (Hookean;
    /// a Hertzian collision's depends on the speed:
    /// `analytic::hertz_head_on`).
    pub fn collision_time(&self) -> Real {
        debug_assert!(self.hertz.is_none(), "a Hookean collision time");
        let w0 = (self.kn / self.m_eff).sqrt();
        let zeta = self.beta_n / (2.0 * (self.m_eff * self.kn).sqrt());
        std::f64::consts::PI / (w0 * (1.0 - zeta * zeta).sqrt())
    }
}

/// What one contact does to the first body (`i`) of the pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForce {
    /// Total force on `i`, N (the other body gets minus this).
    pub force: Vec3,
    /// n x F_t, N: the torque on `i` is r_i times this, and on the other
    /// body r_j times this (both lever arms point along the normal).
    pub torque_dir: Vec3,
    /// The normal force F_n, N: zero when clamped, negative when a
    /// pulling dashpot (`ContactParams::pulls`) pulls.
    pub normal: Real,
}

/// x when x > 0, else +0 (also for -0 and NaN). Written as a select rather
/// than `f64::max`, whose sign of a zero result is unspecified, so that the
/// lane kernel (`forces::avx512`, a masked move) gives the same bits.
#[inline(always)]
pub fn positive_part(x: Real) -> Real {
    if x > 0.0 {
        x
    } else {
        0.0
    }
}

/// The contact law. `n` is the unit normal from `i` towards the other body,
/// `delta` > 0 the overlap, `v_rel` the velocity of `i`'s contact point
/// relative to the other's, `spring` the stored tangential displacement of
/// `i` relative to the other (updated in place), `dt` the step.
/// `FRICTION = false` compiles the tangential part away (mu = 0 scenes).
#[inline(always)]
pub fn contact_force<const FRICTION: bool>(
    p: &ContactParams,
    delta: Real,
    n: &Vec3,
    v_rel: &Vec3,
    spring: &mut Vec3,
    dt: Real,
) -> ContactForce {
    let (kn, beta_n, kt, beta_t) = p.at(delta);
    let vn = v_rel.dot(n);
    // Approaching (vn > 0) adds to the repulsion; never attractive unless
    // the dashpot may pull. The friction limit takes the compression
    // alone: a pulling contact is pressed by nothing, so it transmits no
    // tangential force (|F_n| would give a separating pair friction).
    let raw = kn * delta + beta_n * vn;
    let pressed = positive_part(raw);
    let fn_mag = if p.pulls { raw } else { pressed };
    let mut force = -fn_mag * n;
    let mut torque_dir = Vec3::zeros();
    if FRICTION {
        let vt = v_rel - vn * n;
        // Turn the stored spring into the current tangent plane, keeping its length.
        let old2 = spring.norm_squared();
        if old2 > 0.0 {
            let mut s = *spring - spring.dot(n) * n;
            let new2 = s.norm_squared();
            if new2 > 0.0 {
                s *= (old2 / new2).sqrt();
            }
            *spring = s;
        }
        *spring += vt * dt;
        let mut ft = -kt * *spring - beta_t * vt;
        let limit = p.mu * pressed;
        let ft2 = ft.norm_squared();
        if ft2 > limit * limit {
            // Gross slip: force on the Coulomb limit, spring set so that
            // spring plus dashpot give that force.
            ft *= limit / ft2.sqrt();
            *spring = -(ft + beta_t * vt) / kt;
        }
        force += ft;
        torque_dir = n.cross(&ft);
    }
    ContactForce {
        force,
        torque_dir,
        normal: fn_mag,
    }
}
