//! Springs inside the projection ([`crate::SpringMode::Constraint`]): each spring is a
//! compliant distance constraint whose compliance follows the law's tangent at the
//! substep's starting extension, with its dashpot as XPBD damping and its Maxwell
//! branch by backward Euler ([`crate::constraints::spring_constraint`]). Every sweep
//! projects them first, forward and then backward (a symmetric sweep), before the
//! island's strain limits. The spring pass adds no force and there is no dashpot solve.

use crate::solver::island::Island;
use crate::solver::step::Frame;
use crate::solver::system::System;
use crate::solver::views::Views;

/// Build each island's spring constraints the first time they are needed.
pub(super) fn prepare(sys: &mut System) {
    if !sys.plan.springs {
        return;
    }
    let w = &sys.nodes.inv_masses;
    for isl in &mut sys.islands {
        if isl.plan.springs && !isl.spring_constraints.built {
            let n = isl.len as usize;
            isl.spring_constraints
                .build(&isl.springs, n, &w[isl.nodes()]);
        }
    }
}

/// The substep's forces: the external ones only; the Maxwell states relaxed to the
/// starting extensions and the constraints' compliances and targets set from them.
pub(super) fn forces(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    let p = isl.plan;
    let dt = fr.dt;
    let x = bytemuck::cast_slice::<glam::Vec3, f32>(vw.x);
    let f = bytemuck::cast_slice_mut::<glam::Vec3, f32>(vw.f);
    if fr.plan.external_forces && !vw.ext.is_empty() {
        f.copy_from_slice(bytemuck::cast_slice(vw.ext));
    } else {
        f.fill(0.0);
    }
    if p.springs {
        let sp = &mut isl.springs;
        if p.maxwell {
            crate::constraints::spring_constraint::relax_maxwell(sp, vw.x, dt);
        }
        isl.spring_constraints
            .update_compliances(vw.x, &sp.maxwell_state, dt);
    } else if p.maxwell {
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

/// The spring constraints' multipliers back to zero.
pub(super) fn reset(isl: &mut Island) {
    if isl.plan.springs {
        isl.spring_constraints.limits.lambdas.fill(0.0);
    }
}

/// One symmetric sweep over the island's spring constraints (bilateral, never
/// skipped).
pub(super) fn project(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    if isl.plan.springs {
        isl.spring_constraints
            .project(vw.x, vw.xp, vw.w, &fr.ctx, vw.imp, fr.kernels, fr.solver);
    }
}
