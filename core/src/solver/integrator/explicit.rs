//! The seed's integrator ([`crate::SpringMode::Explicit`]): the springs are forces at
//! the substep's start, fed to the prediction.
//!
//! Per substep and island: the law's force `f_el(e)` and the dashpots kept explicit
//! (`b1 ė`) per spring, gathered per node onto the external forces; the Maxwell
//! branches' forces with their internal states advanced; then the dashpots the
//! [`crate::solver::Dashpot`] mode makes implicit, by backward Euler on the starting
//! velocities ([`crate::solver::dashpot`]). Conditionally stable in the elastic part
//! ([`crate::solver::bound`]); adaptive substepping keeps it inside.

use crate::constraints::sweep::with_lanes;
use crate::solver::island::Island;
use crate::solver::step::Frame;
use crate::solver::system::System;
use crate::solver::views::Views;
use crate::solver::Dashpot;
use glam::Vec3;

/// Split each island's dashpots between the explicit force and the implicit solve
/// for substep length `dt` (kept while mode and `dt` stay the same).
pub(super) fn prepare(sys: &mut System, mode: Dashpot, dt: f32) {
    if !sys.plan.dashpots {
        return;
    }
    let w = &sys.nodes.inv_masses;
    for isl in &mut sys.islands {
        if isl.plan.dashpots && isl.dashpot_split.made_for != Some((mode, dt)) {
            let wi = &w[isl.nodes()];
            isl.dashpot_split.make(&isl.springs.params(), wi, dt, mode);
        }
    }
}

/// The substep's forces and the implicit dashpot solve (see the module docs).
pub(super) fn forces(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    let p = isl.plan;
    let dt = fr.dt;
    {
        let x = bytemuck::cast_slice::<Vec3, f32>(vw.x);
        let f = bytemuck::cast_slice_mut::<Vec3, f32>(vw.f);
        let ext: &[f32] = if fr.plan.external_forces {
            bytemuck::cast_slice(vw.ext)
        } else {
            &[]
        };
        if p.springs {
            let v = bytemuck::cast_slice::<Vec3, f32>(vw.v);
            let mut sp = isl.springs.params();
            if p.dashpots {
                sp.b1 = &isl.dashpot_split.b1_explicit;
            }
            let out = &mut isl.per_spring;
            with_lanes!(fr.kernels, L => {
                viscera_simd::kernels::per_spring_forces::<L>(x, v, &sp, p.dashpots, out);
            });
            viscera_simd::gather_per_node(&isl.spring_adjacency, out, ext, f);
        } else if !ext.is_empty() {
            f.copy_from_slice(ext);
        } else {
            f.fill(0.0);
        }
        if p.maxwell {
            let sp = &mut isl.springs;
            viscera_simd::maxwell_forces(
                x,
                &sp.a,
                &sp.b,
                &sp.rest_lengths,
                &sp.maxwell_stiffness,
                &sp.maxwell_viscosity,
                &mut sp.maxwell_state,
                dt,
                f,
            );
        }
    }
    if p.dashpots && !isl.dashpot_split.a.is_empty() {
        crate::solver::dashpot::solve(
            vw.x,
            vw.v,
            vw.m,
            vw.w,
            &isl.dashpot_split.implicit_params(),
            &isl.dashpot_split.adjacency,
            dt,
            &mut isl.dashpot,
        );
    }
}

/// The law's force (with the full dashpot `b1`) and the Maxwell branches' force at
/// their current internal state, added to `o`.
pub(super) fn internal_forces(isl: &Island, x: &[Vec3], v: &[Vec3], o: &mut [Vec3]) {
    let xf = bytemuck::cast_slice::<Vec3, f32>(x);
    let vf = bytemuck::cast_slice::<Vec3, f32>(v);
    let of = bytemuck::cast_slice_mut::<Vec3, f32>(o);
    viscera_simd::spring_forces(xf, vf, &isl.springs.params(), true, of);
    let sp = &isl.springs;
    for s in 0..sp.len() {
        let km = sp.maxwell_stiffness[s];
        if km <= 0.0 {
            continue;
        }
        let (i, j) = (sp.a[s] as usize, sp.b[s] as usize);
        let d = x[j] - x[i];
        let l = d.length();
        if l > 0.0 {
            let f = d / l * (km * (l - sp.rest_lengths[s] - sp.maxwell_state[s]));
            o[i] += f;
            o[j] -= f;
        }
    }
}
