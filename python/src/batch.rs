//! `Batch`: many worlds stepped together on rayon's threads with the GIL released
//! (viscera's `batch` module: each world is stepped exactly as alone, so the results
//! are bit-identical to stepping them one by one).

use crate::errors::{guard, invalid, panic_message, state, InternalError};
use crate::world::{PyWorld, State};
use pyo3::prelude::*;
use rayon::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

/// Worlds stepped together, in parallel, with the GIL released.
///
/// `Batch(worlds, threads=None)`: the worlds are shared, not copied: after
/// `batch.step()` each `World` object in the list has advanced, and the program sets
/// each world's inputs (tool poses, targets, forces) through it between steps. The
/// work is split over the worlds (one world per task), on rayon's global pool or on
/// a pool of `threads` threads; each world is stepped exactly as `World.step()`
/// steps it alone, so the results are bit-identical to stepping them one by one. A
/// world may appear once per batch. While a batch steps, a call on one of its worlds
/// from another Python thread waits until the step ends.
#[pyclass(module = "viscera", name = "Batch")]
pub struct PyBatch {
    worlds: Vec<Py<PyWorld>>,
    states: Vec<Arc<Mutex<State>>>,
    pool: Option<rayon::ThreadPool>,
}

/// Lock every world without waiting: a world busy elsewhere is an error.
fn lock_all(states: &[Arc<Mutex<State>>]) -> PyResult<Vec<MutexGuard<'_, State>>> {
    let mut out = Vec::with_capacity(states.len());
    for (i, m) in states.iter().enumerate() {
        let g = match m.try_lock() {
            Ok(g) => g,
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => {
                return Err(state(format!(
                    "world {i} of the batch is in use on another thread"
                )))
            }
        };
        if g.poisoned {
            return Err(InternalError::new_err(format!(
                "world {i} of the batch was left unusable by an earlier panic"
            )));
        }
        out.push(g);
    }
    Ok(out)
}

impl PyBatch {
    fn run(&self, py: Python<'_>, n: u64, script: bool) -> PyResult<()> {
        let mut guards = lock_all(&self.states)?;
        let mut refs: Vec<&mut State> = guards.iter_mut().map(|g| &mut **g).collect();
        if script {
            for (i, s) in refs.iter().enumerate() {
                if !s.scripted() {
                    return Err(state(format!(
                        "world {i} of the batch was made by the builder: it has no script (use step())"
                    )));
                }
            }
        }
        let pool = self.pool.as_ref();
        // One result per world: None, or the panic's message (the world is poisoned).
        let failures: Vec<Option<String>> = py.detach(|| {
            let work = |refs: &mut Vec<&mut State>| -> Vec<Option<String>> {
                refs.par_iter_mut()
                    .map(|s| {
                        s.poisoned = true;
                        match catch_unwind(AssertUnwindSafe(|| s.run(n, script))) {
                            Ok(_) => {
                                s.poisoned = false;
                                None
                            }
                            Err(p) => Some(panic_message(p.as_ref())),
                        }
                    })
                    .collect()
            };
            match pool {
                Some(p) => p.install(|| work(&mut refs)),
                None => work(&mut refs),
            }
        });
        if let Some((i, Some(msg))) = failures.iter().enumerate().find(|(_, f)| f.is_some()) {
            return Err(InternalError::new_err(format!(
                "internal error (a panic in viscera, caught) in world {i} of the batch: {msg}"
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl PyBatch {
    #[new]
    #[pyo3(signature = (worlds, threads = None))]
    fn new(worlds: Vec<Py<PyWorld>>, threads: Option<usize>, py: Python<'_>) -> PyResult<Self> {
        guard(|| {
            let states: Vec<Arc<Mutex<State>>> =
                worlds.iter().map(|w| w.borrow(py).state.clone()).collect();
            for i in 0..states.len() {
                for j in 0..i {
                    if Arc::ptr_eq(&states[i], &states[j]) {
                        return Err(invalid(format!(
                            "worlds {j} and {i} are the same world: a world may appear once in a batch (use World.copy())"
                        )));
                    }
                }
            }
            let pool = match threads {
                None => None,
                Some(0) => return Err(invalid("threads = 0: give at least 1 (or None)")),
                Some(t) => Some(
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(t)
                        .build()
                        .map_err(|e| invalid(format!("threads = {t}: {e}")))?,
                ),
            };
            Ok(Self {
                worlds,
                states,
                pool,
            })
        })
    }

    /// Step every world `n` frames (default 1) without the scripts, in parallel,
    /// with the GIL released.
    #[pyo3(signature = (n = 1))]
    fn step(&self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.run(py, n, false)
    }

    /// Play every world's script `n` frames (default 1), in parallel, with the GIL
    /// released (every world must have a script).
    #[pyo3(signature = (n = 1))]
    fn advance(&self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.run(py, n, true)
    }

    /// The worlds, in order (the same objects the batch was made from).
    #[getter]
    fn worlds(&self, py: Python<'_>) -> Vec<Py<PyWorld>> {
        self.worlds.iter().map(|w| w.clone_ref(py)).collect()
    }

    /// Every world's positions: a list of `(n_i, 3)` float32 arrays (copies).
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, numpy::PyArray2<f32>>>> {
        self.states
            .iter()
            .map(|m| {
                let g = crate::world::lock(py, m)?;
                Ok(crate::arrays::flat3_array(
                    py,
                    g.world().nodes().positions_flat(),
                ))
            })
            .collect()
    }

    fn __len__(&self) -> usize {
        self.worlds.len()
    }

    fn __getitem__(&self, py: Python<'_>, i: isize) -> PyResult<Py<PyWorld>> {
        let n = self.worlds.len() as isize;
        let k = if i < 0 { i + n } else { i };
        if !(0..n).contains(&k) {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "world {i} does not exist (the batch has {n})"
            )));
        }
        Ok(self.worlds[k as usize].clone_ref(py))
    }
}

/// Register the class.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBatch>()?;
    Ok(())
}
