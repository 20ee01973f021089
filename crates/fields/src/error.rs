//! The typed error of field construction: which parameter of which field is wrong, and why.

use std::fmt;

use glam::DVec3;

use crate::MacGridError;

/// Why a field could not be built from its configuration.
#[derive(Clone, Debug, PartialEq)]
pub enum FieldConfigError {
    /// A scalar parameter is out of its range.
    InvalidParameter {
        /// The field (or type) whose configuration is wrong, e.g. `"Enright"`.
        field: &'static str,
        /// The parameter, e.g. `"period"`.
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// A vector parameter is out of its range.
    InvalidVector {
        /// The field whose configuration is wrong.
        field: &'static str,
        /// The parameter, e.g. `"axis"`.
        parameter: &'static str,
        /// The value given.
        value: DVec3,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// The MAC grid of a sampled field is invalid, or sampling its source failed.
    MacGrid(MacGridError),
}

impl FieldConfigError {
    pub(crate) fn invalid(
        field: &'static str,
        parameter: &'static str,
        value: f64,
        requirement: &'static str,
    ) -> Self {
        Self::InvalidParameter {
            field,
            parameter,
            value,
            requirement,
        }
    }

    pub(crate) fn invalid_vector(
        field: &'static str,
        parameter: &'static str,
        value: DVec3,
        requirement: &'static str,
    ) -> Self {
        Self::InvalidVector {
            field,
            parameter,
            value,
            requirement,
        }
    }
}

impl fmt::Display for FieldConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter {
                field,
                parameter,
                value,
                requirement,
            } => write!(
                f,
                "{field}: parameter `{parameter}` is {value}, but it must be {requirement}"
            ),
            Self::InvalidVector {
                field,
                parameter,
                value,
                requirement,
            } => write!(
                f,
                "{field}: parameter `{parameter}` is {value}, but it must be {requirement}"
            ),
            Self::MacGrid(e) => write!(f, "sampled MAC grid: {e}"),
        }
    }
}

impl std::error::Error for FieldConfigError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::MacGrid(e) => Some(e),
            _ => None,
        }
    }
}

impl From<MacGridError> for FieldConfigError {
    fn from(e: MacGridError) -> Self {
        Self::MacGrid(e)
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(
    field: &'static str,
    parameter: &'static str,
    value: f64,
) -> Result<f64, FieldConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(FieldConfigError::invalid(
            field,
            parameter,
            value,
            "finite and > 0",
        ))
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(
    field: &'static str,
    parameter: &'static str,
    value: f64,
) -> Result<f64, FieldConfigError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(FieldConfigError::invalid(field, parameter, value, "finite"))
    }
}

/// Checks that every coordinate of `value` is finite.
pub(crate) fn finite_vector(
    field: &'static str,
    parameter: &'static str,
    value: DVec3,
) -> Result<DVec3, FieldConfigError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(FieldConfigError::invalid_vector(
            field, parameter, value, "finite",
        ))
    }
}
