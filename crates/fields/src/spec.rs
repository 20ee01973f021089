//! The serialisable description of a field, as scenario files name it, and its builder.
//!
//! Each variant wraps the configuration struct of one field; RON writes a newtype variant
//! around a struct with double parentheses or with the struct's name:
//! `Enright((period: 3.0))` or `Enright(EnrightConfig(period: 3.0))` (a file starting with
//! `#![enable(unwrap_variant_newtypes)]` may write `Enright(period: 3.0)`). Unknown fields are
//! rejected; missing fields take the documented defaults where there are any.

use serde::{Deserialize, Serialize};

use crate::{
    CurlNoiseConfig, CurlNoiseField, ElTopoCurlNoiseConfig, ElTopoCurlNoiseField, EnrightConfig,
    EnrightField, FieldConfigError, MacGridField, MacGridGeometry, RigidRotationConfig,
    RigidRotationField, StrainConfig, StrainField, UniformTranslationConfig,
    UniformTranslationField, VelocityField,
};

/// A velocity field by name and parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum FieldSpec {
    /// [`EnrightField`].
    Enright(EnrightConfig),
    /// [`ElTopoCurlNoiseField`].
    ElTopoCurlNoise(ElTopoCurlNoiseConfig),
    /// [`CurlNoiseField`].
    CurlNoise(CurlNoiseConfig),
    /// [`RigidRotationField`].
    RigidRotation(RigidRotationConfig),
    /// [`StrainField`] (merge or split).
    Strain(StrainConfig),
    /// [`UniformTranslationField`].
    UniformTranslation(UniformTranslationConfig),
    /// A [`MacGridField`] filled by sampling another field.
    SampledMacGrid(SampledMacGridConfig),
}

/// A MAC grid filled from another field at one instant.
/// RON: `SampledMacGrid((source: Enright(()), grid: (origin: (0.0, 0.0, 0.0), spacing: 0.03125,
/// dims: (32, 32, 32)), sample_time: 0.0))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampledMacGridConfig {
    /// The field sampled on the faces.
    pub source: Box<FieldSpec>,
    /// The grid (validated when read).
    pub grid: MacGridGeometry,
    /// The time at which `source` is sampled (default 0); the grid field is then steady.
    #[serde(default)]
    pub sample_time: f64,
}

impl FieldSpec {
    /// Builds the field.
    ///
    /// # Errors
    /// The [`FieldConfigError`] of the field's constructor, naming the offending parameter;
    /// for a sampled grid also a non-finite sampling time or a non-finite sampled value.
    pub fn build(&self) -> Result<Box<dyn VelocityField>, FieldConfigError> {
        Ok(match self {
            FieldSpec::Enright(c) => Box::new(EnrightField::try_new(*c)?),
            FieldSpec::ElTopoCurlNoise(c) => Box::new(ElTopoCurlNoiseField::new(*c)),
            FieldSpec::CurlNoise(c) => Box::new(CurlNoiseField::try_new(*c)?),
            FieldSpec::RigidRotation(c) => Box::new(RigidRotationField::try_new(*c)?),
            FieldSpec::Strain(c) => Box::new(StrainField::try_new(*c)?),
            FieldSpec::UniformTranslation(c) => Box::new(UniformTranslationField::try_new(*c)?),
            FieldSpec::SampledMacGrid(c) => {
                let sample_time =
                    crate::error::finite("SampledMacGrid", "sample_time", c.sample_time)?;
                let source = c.source.build()?;
                Box::new(MacGridField::sample(c.grid, &source, sample_time)?)
            }
        })
    }
}
