//! Whether static friction can hold a part that must resist a force and a torque at once.
//!
//! A disc pressed on the table with uniform pressure can supply at most `F_max = μs·N` of
//! force (no torque) or `M_max = (2/3)·μs·N·R` of torque (no force), but not both: the patch's
//! friction is one budget, and a load that needs both uses it up sooner than either limit
//! alone says. The set of loads static friction can hold is the disc's *limit surface*;
//! for a uniform-pressure disc it is close to the ellipse
//! `(F/F_max)² + (M/M_max)² ≤ 1` (Goyal, Ruina & Papadopoulos 1991; Howe & Cutkosky 1996).
//! Checked apart (|F| ≤ F_max and |M| ≤ M_max), a part that must resist both is held
//! where it would slip.
//!
//! The exact surface (the patch integrated at μ = μs about each instantaneous centre of
//! rotation) meets the ellipse at both ends and bulges inward between them: at F = 0.6 F_max it
//! holds M = 0.723 M_max where the ellipse says 0.8 (see the test); along the worst direction
//! the ellipse reaches about 7 % further out. So a part that must resist both slips a little
//! later here than on the real surface, though far earlier than under the separate checks,
//! whose corner (F_max, M_max) sits 41 % beyond the ellipse.

/// The share of the limit surface that holding `force_n` and `torque_n_m` together uses
/// (magnitudes): static friction holds the part iff it is at most 1. A part pressed on the
/// table by `normal_n` with friction `mu_static` over a disc of `radius_m`. A load of zero
/// uses none of it, even without friction.
pub fn load_fraction(force_n: f64, torque_n_m: f64, mu_static: f64, normal_n: f64, radius_m: f64) -> f64 {
    let force_max_n = mu_static * normal_n;
    let torque_max_n_m = 2.0 / 3.0 * force_max_n * radius_m;
    // 0/0 (no load, no friction) is none of the surface; a load against none is infinite.
    let share = |load: f64, max: f64| if load == 0.0 { 0.0 } else { load / max };
    let (f, m) = (share(force_n.abs(), force_max_n), share(torque_n_m.abs(), torque_max_n_m));
    f * f + m * m
}

/// Whether static friction holds the part under `force_n` and `torque_n_m` together (see
/// [`load_fraction`]).
pub fn holds(force_n: f64, torque_n_m: f64, mu_static: f64, normal_n: f64, radius_m: f64) -> bool {
    load_fraction(force_n, torque_n_m, mu_static, normal_n, radius_m) <= 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::friction::{FrictionLaw, Patch};
    use crate::surface::LocalFriction;
    use nalgebra::Vector2;

    const MU: f64 = 0.17;
    const N: f64 = 7.848;
    const R: f64 = 0.03;
    const F_MAX: f64 = MU * N;
    const M_MAX: f64 = 2.0 / 3.0 * MU * N * R;

    #[test]
    fn pure_slide_holds_up_to_mu_n() {
        assert!(holds(F_MAX, 0.0, MU, N, R));
        assert!(holds(-F_MAX, 0.0, MU, N, R), "either sign");
        assert!(!holds(F_MAX * (1.0 + 1e-9), 0.0, MU, N, R));
    }

    #[test]
    fn pure_spin_holds_up_to_two_thirds_mu_n_r() {
        assert!(holds(0.0, M_MAX, MU, N, R));
        assert!(holds(0.0, -M_MAX, MU, N, R));
        assert!(!holds(0.0, M_MAX * (1.0 + 1e-9), MU, N, R));
    }

    #[test]
    fn a_force_leaves_less_torque() {
        // 0.6² + 0.8² = 1: at 60 % of the force limit, 80 % of the torque limit and no more.
        assert!(holds(0.6 * F_MAX, 0.8 * M_MAX * (1.0 - 1e-12), MU, N, R));
        assert!(!holds(0.6 * F_MAX, 0.81 * M_MAX, MU, N, R));
    }

    #[test]
    fn no_load_is_held_even_without_friction() {
        assert!(holds(0.0, 0.0, 0.0, N, R));
        assert!(!holds(1e-12, 0.0, 0.0, N, R));
    }

    #[test]
    fn the_exact_surface_lies_a_little_inside_the_ellipse() {
        // Points of the exact surface: the patch's friction at μ = μs for a slip and a spin
        // (the slip direction rotates about an instantaneous centre). Find the spin at which
        // the force is 0.6 F_max by bisection, and read the torque there.
        let law = FrictionLaw {
            mu_kinetic: MU,
            mu_static: MU,
            stribeck_velocity_m_per_s: 1.0,
            viscous_n_s_per_m: 0.0,
        };
        let patch = Patch::new(R, 48, 96);
        let at = |spin: f64| {
            patch.force_and_torque(&law, N, Vector2::new(1e-3, 0.0), spin, &LocalFriction::UNIFORM)
        };
        let (mut lo, mut hi) = (0.0, 10.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if at(mid).0.norm() > 0.6 * F_MAX {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let exact_m = at(lo).1.abs() / M_MAX;
        assert!((exact_m - 0.723).abs() < 0.003, "exact surface at F = 0.6 F_max: M = {exact_m} M_max");
        assert!(!holds(F_MAX, M_MAX, MU, N, R), "the separate checks' corner is far outside");
    }
}
