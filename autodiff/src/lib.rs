//! Tape-based reverse-mode automatic differentiation (filled by the autodiff work).
