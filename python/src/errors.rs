//! The exception classes and the guard every entry point runs in.
//!
//! Every error of the engine becomes a subclass of `viscera.VisceraError` (itself a
//! `ValueError`) carrying the engine's message, which names the body, element, node
//! or file and line at fault. A Rust panic never reaches Python as a panic: [`guard`]
//! catches it and raises `viscera.InternalError` with the panic's message.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

create_exception!(
    viscera,
    VisceraError,
    PyValueError,
    "Base class of every viscera error (a ValueError): the message is the engine's."
);
create_exception!(
    viscera,
    BuildError,
    VisceraError,
    "A scene that does not validate: the message names the body and the element or node at fault."
);
create_exception!(
    viscera,
    MeshError,
    VisceraError,
    "A mesh file that cannot be read or written: the message names the file and the line or byte."
);
create_exception!(
    viscera,
    SceneFileError,
    VisceraError,
    "A scene file (TOML) that cannot be read or built: the message names the file and the key."
);
create_exception!(
    viscera,
    OutOfRangeError,
    VisceraError,
    "A node, body, tool, drive or plane index (or name) the world does not have."
);
create_exception!(
    viscera,
    WrongStateError,
    VisceraError,
    "A call the object cannot serve in its state (a node that is not kinematic, a world without a script, a world in use by a batch)."
);
create_exception!(
    viscera,
    InternalError,
    VisceraError,
    "A panic inside the engine, caught at the boundary; a world it happened in refuses further calls."
);

/// Add the exception classes to the module.
pub(crate) fn register(py: Python<'_>, m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("VisceraError", py.get_type::<VisceraError>())?;
    m.add("BuildError", py.get_type::<BuildError>())?;
    m.add("MeshError", py.get_type::<MeshError>())?;
    m.add("SceneFileError", py.get_type::<SceneFileError>())?;
    m.add("OutOfRangeError", py.get_type::<OutOfRangeError>())?;
    m.add("WrongStateError", py.get_type::<WrongStateError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    Ok(())
}

/// The text of a caught panic.
pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_owned()
    }
}

/// Run `f`, turning a panic into `InternalError`.
pub(crate) fn guard<R>(f: impl FnOnce() -> PyResult<R>) -> PyResult<R> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => Err(InternalError::new_err(format!(
            "internal error (a panic in viscera, caught): {}",
            panic_message(p.as_ref())
        ))),
    }
}

/// A `ValueError`-kind `VisceraError` with `msg`.
pub(crate) fn invalid(msg: impl Into<String>) -> PyErr {
    VisceraError::new_err(msg.into())
}

/// An `OutOfRangeError` with `msg`.
pub(crate) fn range(msg: impl Into<String>) -> PyErr {
    OutOfRangeError::new_err(msg.into())
}

/// A `WrongStateError` with `msg`.
pub(crate) fn state(msg: impl Into<String>) -> PyErr {
    WrongStateError::new_err(msg.into())
}

/// A `WorldError` as the matching exception.
pub(crate) fn world_error(e: viscera::WorldError) -> PyErr {
    use viscera::WorldError as W;
    match e {
        W::NoSuchNode { .. }
        | W::NoSuchTool { .. }
        | W::NoSuchAttachment { .. }
        | W::NoSuchPlane { .. } => range(e.to_string()),
        W::NotKinematic { .. } => state(e.to_string()),
        _ => invalid(e.to_string()),
    }
}
