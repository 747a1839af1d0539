//! `brume.BrumeError`: every brume error raised in Python, with brume's message.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

create_exception!(
    brume,
    BrumeError,
    PyValueError,
    "An error of the brume library (an input outside a routine's range, a malformed file, a \
     parameter out of its domain), with brume's message. A subclass of ValueError."
);

/// The Python exception of a brume error.
pub fn to_py(e: crate::Error) -> PyErr {
    BrumeError::new_err(e.to_string())
}

/// A `BrumeError` with a message of the binding's own (an argument outside what brume accepts,
/// detected before calling the library).
pub fn brume_err(msg: impl Into<String>) -> PyErr {
    BrumeError::new_err(msg.into())
}
