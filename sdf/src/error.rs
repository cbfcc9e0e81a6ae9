use thiserror::Error;

/// Why a shape or scene could not be built. Messages read as "radius must be > 0, got -1" so a
/// caller (the CLI) can prefix the configuration key it came from.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A numeric parameter is outside the range the shape is defined for.
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name as a user would write it (`radius`, `half_extents`).
        name: &'static str,
        /// The condition it must meet, e.g. `> 0`.
        requirement: &'static str,
        /// The offending value.
        value: f32,
    },
    /// A built scene would hold more primitives than [`crate::scene::MAX_PRIMITIVES`].
    #[error("{what} would build {count} primitives, more than the {limit} a scene may hold")]
    TooManyPrimitives {
        /// The parameters that ask for them, as a user would write them.
        what: String,
        /// How many they ask for (saturated at `u64::MAX`).
        count: u64,
        /// The limit.
        limit: usize,
    },
    /// A scene must hold at least one primitive.
    #[error("a scene needs at least one primitive")]
    EmptyScene,
}

/// Result alias for this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks `value > 0` and finite.
pub(crate) fn positive(name: &'static str, value: f32) -> Result<f32> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { name, requirement: "> 0 and finite", value })
    }
}

/// Checks `value >= 0` and finite.
pub(crate) fn non_negative(name: &'static str, value: f32) -> Result<f32> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { name, requirement: ">= 0 and finite", value })
    }
}

/// Checks every component is finite (centres, endpoints).
pub(crate) fn finite(name: &'static str, v: crate::Vec3) -> Result<crate::Vec3> {
    match v.iter().find(|c| !c.is_finite()) {
        None => Ok(v),
        Some(&value) => Err(Error::InvalidParameter { name, requirement: "finite", value }),
    }
}

/// Checks every component is `> 0` and finite (half extents, radii).
pub(crate) fn positive_vec(name: &'static str, v: crate::Vec3) -> Result<crate::Vec3> {
    for &c in v.iter() {
        positive(name, c)?;
    }
    Ok(v)
}
