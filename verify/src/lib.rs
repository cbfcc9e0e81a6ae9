//! Reference comparisons and gradient checks for the toolkit.
