//! Sleeping: an island (with the islands it touches, its contact group) that has been
//! at rest for long enough stops being stepped, and wakes when something acts on it.
//!
//! After each frame [`System::sleep_pass`] counts, per island, the frames in a row in
//! which its whole contact group was at rest: no movable node faster than
//! [`SleepParams::speed`], no kinematic node moved, no Maxwell branch (whose internal
//! state keeps relaxing while the nodes are still). A group whose islands have all
//! been at rest for [`SleepParams::frames`] frames falls asleep as a whole. A sleeping
//! island's nodes are immovable to the constraints that couple islands
//! ([`System::awake_w`]); the coupling after the broad phase wakes it when an awake
//! island comes near (see [`super::collision`]), and any change from outside that concerns its nodes
//! wakes it ([`System::wake_node`]).

use super::system::System;

/// When an island at rest falls asleep (see [`crate::World::set_sleeping`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SleepParams {
    /// Every movable node slower than this (m/s)…
    pub speed: f32,
    /// …for this many frames in a row, with no kinematic node moving and no contact
    /// with another awake island, and the island sleeps.
    pub frames: u32,
}

impl Default for SleepParams {
    /// 0.1 mm/s for half a second at 60 frames per second.
    fn default() -> Self {
        Self {
            speed: 1e-4,
            frames: 30,
        }
    }
}

impl System {
    /// Put island `k` to sleep or wake it (its rest count starts again either way).
    pub fn set_island_asleep(&mut self, k: usize, asleep: bool) {
        let Some(isl) = self.islands.get_mut(k) else {
            return;
        };
        isl.still_frames = 0;
        if isl.asleep == asleep {
            return;
        }
        isl.asleep = asleep;
        let r = isl.nodes();
        self.frozen[r.clone()].fill(asleep);
        if asleep {
            self.asleep_count += 1;
            self.awake_w[r].fill(0.0);
        } else {
            self.asleep_count -= 1;
            self.awake_w[r.clone()].copy_from_slice(&self.nodes.inv_masses[r]);
        }
    }

    /// Wake the island of world node `i` (something from outside changed what acts
    /// on it: its energy check's quiet stretch ends too).
    pub fn wake_node(&mut self, i: usize) {
        let k = self.island_of(i);
        self.set_island_asleep(k, false);
        self.energy.drive(k);
    }

    /// Wake every island (and end every island's quiet stretch).
    pub fn wake_all(&mut self) {
        for k in 0..self.islands.len() {
            self.set_island_asleep(k, false);
        }
        self.energy.drive_all();
    }

    /// Whether every island is asleep (the step then has nothing to do).
    #[must_use]
    pub fn all_asleep(&self) -> bool {
        !self.islands.is_empty() && self.asleep_count == self.islands.len()
    }

    /// After a step: count the frames each contact group has been at rest, and put
    /// the groups at rest long enough to sleep, each as a whole.
    pub fn sleep_pass(&mut self, p: SleepParams) {
        let n = self.islands.len();
        for k in 0..n {
            let rest = !self.islands[k].asleep && self.island_at_rest(k, p.speed);
            let isl = &mut self.islands[k];
            isl.rest = rest;
            isl.group_rest = true;
            isl.group_ready = true;
        }
        let isl = &mut self.islands;
        for k in 0..n {
            if !isl[k].asleep && !isl[k].rest {
                let g = isl[k].group as usize;
                isl[g].group_rest = false;
            }
        }
        for k in 0..n {
            if isl[k].asleep {
                continue;
            }
            let g = isl[k].group as usize;
            if isl[g].group_rest {
                isl[k].still_frames = isl[k].still_frames.saturating_add(1);
            } else {
                isl[k].still_frames = 0;
            }
            if isl[k].still_frames < p.frames {
                isl[g].group_ready = false;
            }
        }
        for k in 0..n {
            let g = self.islands[k].group as usize;
            if !self.islands[k].asleep && self.islands[g].group_ready {
                self.set_island_asleep(k, true);
            }
        }
    }

    /// Island `k`: no movable node faster than `speed`, no kinematic node of it moved
    /// in the last frame, no Maxwell branch.
    fn island_at_rest(&self, k: usize, speed: f32) -> bool {
        let isl = &self.islands[k];
        if isl.plan.maxwell {
            return false;
        }
        let r = isl.nodes();
        let moved = self
            .kinematic_nodes
            .iter()
            .zip(self.kinematic_start.iter().zip(&self.kinematic_targets))
            .any(|(&i, (a, b))| r.contains(&(i as usize)) && a != b);
        if moved {
            return false;
        }
        let s2 = speed * speed;
        self.nodes.velocities[r.clone()]
            .iter()
            .zip(&self.nodes.inv_masses[r])
            .all(|(v, &w)| w <= 0.0 || v.length_squared() <= s2)
    }
}
