//! Collision's once-a-frame part: the broad phase (a spatial hash over the
//! primitives' boxes, inflated by how far a node can move in the frame) collects the
//! candidate contact pairs; the islands they join are coupled (woken, and grouped so
//! that they sleep and are judged together); and the pairs are prepared and coloured
//! for the projection, whose narrow phase runs in every sweep
//! ([`crate::constraints::Contacts`]).

use super::island::Island;
use super::system::System;
use crate::constraints::PairKind;
use crate::geometry::collide::Aabb;

impl System {
    /// The frame's collision stage: the broad phase, the coupling of the islands it
    /// joins and the contacts' preparation (all timed into
    /// [`System::collision_seconds`], which starts the frame at zero), then which
    /// islands have contact candidates this frame (the tet repair is suspended
    /// there, and the energy check ends their quiet stretch) and which carry loads
    /// (the repair is suspended there too).
    pub(super) fn collide(&mut self, frame_dt: f32) {
        self.collision_seconds = 0.0;
        if self.plan.contacts {
            self.broad_phase(frame_dt);
            self.couple_islands();
            let t0 = std::time::Instant::now();
            self.contacts.prepare(&self.colliders, self.nodes.len());
            self.collision_seconds += t0.elapsed().as_secs_f64();
        }
        self.in_contact.clear();
        self.in_contact.resize(self.islands.len(), false);
        if self.plan.contacts {
            let (col, ct) = (&self.colliders, &self.contacts);
            for k in 0..ct.len() {
                let na = col.sphere_nodes[ct.a[k] as usize];
                let nb = match ct.kinds[k] {
                    PairKind::SphereSphere => col.sphere_nodes[ct.b[k] as usize],
                    PairKind::SphereTriangle => col.triangles[ct.b[k] as usize][0],
                };
                for i in [na, nb] {
                    let k = self.island_of(i as usize);
                    self.in_contact[k] = true;
                }
            }
        }
        let forces = &self.nodes.external_forces;
        let loaded = self.plan.external_forces;
        for (isl, &c) in self.islands.iter_mut().zip(&self.in_contact) {
            // Pressed by a contact, or by loads on its nodes (see the tet repair's
            // docs: a tet held inverted by what presses it is not repaired).
            let pressed = loaded && forces[isl.nodes()].iter().any(|f| *f != glam::Vec3::ZERO);
            isl.tet_volumes.repair_suspended = c || pressed;
        }
    }

    /// Candidate contact pairs for the coming frame: boxes of every primitive,
    /// inflated by how far its nodes can move in the frame (capped at 5 cm), through
    /// the spatial hash.
    pub fn broad_phase(&mut self, frame_dt: f32) {
        let start = std::time::Instant::now();
        let x = &self.nodes.positions;
        // How far node i may move this frame: its speed times the frame for dynamic
        // nodes, its step to the target for kinematic ones (plus a small slack); each
        // box is inflated by its own nodes' reach, so a pair closing in from both
        // sides is still found.
        let v = &self.nodes.velocities;
        let reach = |i: usize| -> f32 {
            let k = self.kinematic_slot[i];
            let r = if k != u32::MAX {
                (self.kinematic_targets[k as usize] - x[i]).length()
            } else {
                v[i].length() * frame_dt
            };
            r.min(0.05) + 1e-4
        };
        let col = &self.colliders;
        self.sphere_boxes.clear();
        for (&n, &r) in col.sphere_nodes.iter().zip(&col.sphere_radii) {
            let p = x[n as usize];
            let e = glam::Vec3::splat(r + reach(n as usize));
            self.sphere_boxes.push(Aabb {
                min: p - e,
                max: p + e,
            });
        }
        self.triangle_boxes.clear();
        for (t, &h) in col.triangles.iter().zip(&col.triangle_thickness) {
            let [a, b, c] = t.map(|k| x[k as usize]);
            let m = t.iter().map(|&k| reach(k as usize)).fold(0.0, f32::max);
            let e = glam::Vec3::splat(h + m);
            self.triangle_boxes.push(Aabb {
                min: a.min(b).min(c) - e,
                max: a.max(b).max(c) + e,
            });
        }
        // Cull by group: a primitive whose box meets no other group's box (and whose
        // group does not collide with itself) can be in no pair the filter accepts, so
        // it is left out of the hash (an empty box is skipped). The pairs found are the
        // same; the hash sees only the primitives near another body.
        let groups = col
            .sphere_groups
            .iter()
            .chain(&col.triangle_groups)
            .map(|&g| g as usize + 1)
            .max()
            .unwrap_or(0);
        self.group_boxes.clear();
        self.group_boxes.resize(groups, Aabb::EMPTY);
        for (b, &g) in self.sphere_boxes.iter().zip(&col.sphere_groups) {
            if let Some(gb) = self.group_boxes.get_mut(g as usize) {
                *gb = gb.union(*b);
            }
        }
        for (b, &g) in self.triangle_boxes.iter().zip(&col.triangle_groups) {
            if let Some(gb) = self.group_boxes.get_mut(g as usize) {
                *gb = gb.union(*b);
            }
        }
        let gb = &self.group_boxes;
        let near_other = |b: &Aabb, g: u32| -> bool {
            let g = g as usize;
            col.self_collision.get(g).copied().unwrap_or(false)
                || gb
                    .iter()
                    .enumerate()
                    .any(|(h, o)| h != g && o.is_valid() && o.overlaps(b))
        };
        let cull = !self.no_group_culling;
        for (b, &g) in self.sphere_boxes.iter_mut().zip(&col.sphere_groups) {
            if cull && !near_other(b, g) {
                *b = Aabb::EMPTY;
            }
        }
        for (b, &g) in self.triangle_boxes.iter_mut().zip(&col.triangle_groups) {
            if cull && !near_other(b, g) {
                *b = Aabb::EMPTY;
            }
        }
        self.contacts.clear();
        let pairs = self.hash.find_pairs(&self.sphere_boxes, |i, j| {
            col.spheres_may_touch(i as usize, j as usize)
        });
        for &(i, j) in pairs {
            self.contacts.push(PairKind::SphereSphere, i, j);
        }
        if !col.triangles.is_empty() {
            let pairs =
                self.hash
                    .find_pairs_between(&self.sphere_boxes, &self.triangle_boxes, |i, t| {
                        col.sphere_triangle_may_touch(i as usize, t as usize)
                    });
            for &(i, t) in pairs {
                self.contacts.push(PairKind::SphereTriangle, i, t);
            }
        }
        self.collision_seconds += start.elapsed().as_secs_f64();
    }

    /// After the broad phase: wake every sleeping island that has a candidate pair
    /// with an awake one (repeatedly, since a woken island wakes its own sleeping
    /// neighbours), find the contact groups, and drop the pairs between sleeping
    /// islands.
    fn couple_islands(&mut self) {
        for (k, isl) in self.islands.iter_mut().enumerate() {
            isl.group = k as u32;
        }
        if self.islands.len() < 2 || self.contacts.is_empty() {
            return;
        }
        let mut pairs = std::mem::take(&mut self.pair_islands);
        pairs.clear();
        {
            let col = &self.colliders;
            let ct = &self.contacts;
            for k in 0..ct.len() {
                let na = col.sphere_nodes[ct.a[k] as usize];
                let nb = match ct.kinds[k] {
                    PairKind::SphereSphere => col.sphere_nodes[ct.b[k] as usize],
                    PairKind::SphereTriangle => col.triangles[ct.b[k] as usize][0],
                };
                pairs.push((
                    self.island_of(na as usize) as u32,
                    self.island_of(nb as usize) as u32,
                ));
            }
        }
        loop {
            let woken = pairs.iter().find_map(|&(a, b)| {
                let (sa, sb) = (
                    self.islands[a as usize].asleep,
                    self.islands[b as usize].asleep,
                );
                (a != b && sa != sb).then_some(if sa { a } else { b })
            });
            match woken {
                Some(k) => self.set_island_asleep(k as usize, false),
                None => break,
            }
        }
        // Contact groups: union of the islands joined by pairs (roots are the lowest
        // island of each group, so the result does not depend on the pair order).
        fn root(isl: &mut [Island], mut k: usize) -> usize {
            while isl[k].group as usize != k {
                let up = isl[k].group as usize;
                isl[k].group = isl[up].group;
                k = up;
            }
            k
        }
        for &(a, b) in &pairs {
            let (ra, rb) = (
                root(&mut self.islands, a as usize),
                root(&mut self.islands, b as usize),
            );
            if ra != rb {
                let (lo, hi) = (ra.min(rb), ra.max(rb));
                self.islands[hi].group = lo as u32;
            }
        }
        for k in 0..self.islands.len() {
            let r = root(&mut self.islands, k);
            self.islands[k].group = r as u32;
        }
        if self.asleep_count > 0 {
            let islands = &self.islands;
            let mut k = 0;
            self.contacts.retain(|_, _, _| {
                let (a, b) = pairs[k];
                k += 1;
                !(islands[a as usize].asleep && islands[b as usize].asleep)
            });
        }
        self.pair_islands = pairs;
    }
}
