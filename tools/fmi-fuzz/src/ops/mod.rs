//! The calls a sequence makes, one module per family; each `op_*` draws its arguments, asks
//! the oracle what the result must be, makes the call and checks it.

mod lifecycle;
mod logging;
pub(crate) mod state;
mod status;
mod values;
