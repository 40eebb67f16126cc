//! The grasp-success model: logistic regression over standardized [`GraspFeatures`], and its
//! JSON file (`fusebot-grasp-success/1`, described in `docs/formats.md`).

use super::features::{FEATURE_NAMES, GraspFeatures};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `format` string of a model file.
pub const MODEL_FORMAT: &str = "fusebot-grasp-success/1";

/// The one input name read from [`GraspFeatures`] that is not in [`FEATURE_NAMES`].
pub const AT_IMAGE_BORDER: &str = "at_image_border";

/// Whether `name` is an input a model can use: a name of [`FEATURE_NAMES`] or
/// [`AT_IMAGE_BORDER`].
pub fn is_feature_name(name: &str) -> bool {
    name == AT_IMAGE_BORDER || FEATURE_NAMES.contains(&name)
}

/// What a model was fitted on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainedOn {
    /// How many grasp attempts.
    pub attempts: usize,
    /// How many of them lifted something.
    pub successes: usize,
    /// The log files read, sorted.
    pub sources: Vec<String>,
    /// The command that fitted the model (empty when fitted from code).
    pub command: String,
}

/// The probability that a planned grasp lifts its item:
/// `p = σ(bias + Σ_j weights[j] · (x_j − mean[j]) / scale[j])`, with `x_j` the feature
/// `features[j]` of a [`GraspFeatures`] (see [`GraspFeatures::value`]), first clamped to the
/// range the training attempts spanned when the model has one ([`GraspSuccessModel::range`]):
/// a model says nothing about a value it never saw, and a feature that barely varied in
/// training (a small `scale`) would otherwise swing the log-odds without bound on a robot's
/// frames.
///
/// The lengths agree, every number is finite, every scale is positive and every range is
/// ordered: kept by construction ([`GraspSuccessModel::new`],
/// [`GraspSuccessModel::with_range`], [`GraspSuccessModel::from_json_str`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSuccessModel {
    features: Vec<String>,
    columns: Vec<usize>,
    mean: Vec<f64>,
    scale: Vec<f64>,
    range: Option<FeatureRange>,
    weights: Vec<f64>,
    bias: f64,
    l2: f64,
    trained_on: TrainedOn,
}

/// The smallest and largest value of each feature over the training attempts.
#[derive(Debug, Clone, PartialEq)]
struct FeatureRange {
    min: Vec<f64>,
    max: Vec<f64>,
}

/// The model file as it is written (field order is the file's order).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    features: Vec<String>,
    mean: Vec<f64>,
    scale: Vec<f64>,
    /// Optional (files fitted before 2026-12-25 have neither): both or neither.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    min: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    max: Option<Vec<f64>>,
    weights: Vec<f64>,
    bias: f64,
    l2: f64,
    trained_on: TrainedOn,
}

/// Why a model could not be built or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The file could not be read.
    #[error("{}: {source}", file.display())]
    Io {
        /// The model file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not JSON of the model's shape (a missing or unknown field, a wrong type).
    #[error("{}: not a grasp-success model: {source}", file.display())]
    Json {
        /// The model file.
        file: PathBuf,
        /// The parser's error (it names the line and column).
        source: serde_json::Error,
    },
    /// A field holds a value the model cannot use.
    #[error("{}: field `{field}` = {value}: {reason}", file.display())]
    Field {
        /// The model file (`<string>` for [`GraspSuccessModel::from_json_str`]).
        file: PathBuf,
        /// The field, e.g. `features[2]` or `scale[0]`.
        field: String,
        /// The value at fault, as written.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The model could not be written ([`crate::io::output`]).
    #[error(transparent)]
    Output(#[from] crate::io::OutputError),
}

fn field_error(file: &Path, field: String, value: String, reason: &str) -> ModelError {
    ModelError::Field {
        file: file.to_path_buf(),
        field,
        value,
        reason: reason.to_string(),
    }
}

/// The column of `name` in [`feature_row`]'s output, or `None` for an unknown name.
pub(crate) fn feature_column(name: &str) -> Option<usize> {
    if name == AT_IMAGE_BORDER {
        return Some(FEATURE_NAMES.len());
    }
    FEATURE_NAMES.iter().position(|n| *n == name)
}

/// Every input of `f`: [`GraspFeatures::values`] then `at_image_border` (0 or 1).
pub(crate) fn feature_row(f: &GraspFeatures) -> [f64; FEATURE_NAMES.len() + 1] {
    let mut row = [0.0; FEATURE_NAMES.len() + 1];
    row[..FEATURE_NAMES.len()].copy_from_slice(&f.values());
    row[FEATURE_NAMES.len()] = f64::from(u8::from(f.at_image_border));
    row
}

impl GraspSuccessModel {
    /// A model from its parts; `Err` names the first part at fault (an unknown or repeated
    /// feature name, lengths that disagree with `features`, a non-finite number, a scale ≤ 0,
    /// a negative `l2`). Errors name the file `<parts>`.
    pub fn new(
        features: Vec<String>,
        mean: Vec<f64>,
        scale: Vec<f64>,
        weights: Vec<f64>,
        bias: f64,
        l2: f64,
        trained_on: TrainedOn,
    ) -> Result<Self, ModelError> {
        Self::checked(
            ModelFile {
                format: MODEL_FORMAT.to_string(),
                features,
                mean,
                scale,
                min: None,
                max: None,
                weights,
                bias,
                l2,
                trained_on,
            },
            Path::new("<parts>"),
        )
    }

    /// The model with the range each feature spanned in training, `min[j] ≤ max[j]`, one pair
    /// per feature: [`GraspSuccessModel::logit`] clamps its inputs to it. `Err` names the
    /// field at fault (file `<parts>`).
    pub fn with_range(self, min: Vec<f64>, max: Vec<f64>) -> Result<Self, ModelError> {
        let range = checked_range(
            Some(min),
            Some(max),
            self.features.len(),
            Path::new("<parts>"),
        )?;
        Ok(Self { range, ..self })
    }

    fn checked(m: ModelFile, file: &Path) -> Result<Self, ModelError> {
        if m.format != MODEL_FORMAT {
            return Err(field_error(
                file,
                "format".into(),
                format!("{:?}", m.format),
                &format!("expected {MODEL_FORMAT:?}"),
            ));
        }
        if m.features.is_empty() {
            return Err(field_error(
                file,
                "features".into(),
                "[]".into(),
                "a model needs at least one feature",
            ));
        }
        let mut columns = Vec::with_capacity(m.features.len());
        for (j, name) in m.features.iter().enumerate() {
            let Some(c) = feature_column(name) else {
                return Err(field_error(
                    file,
                    format!("features[{j}]"),
                    format!("{name:?}"),
                    &format!(
                        "unknown feature (known: {}, {AT_IMAGE_BORDER})",
                        FEATURE_NAMES.join(", ")
                    ),
                ));
            };
            if columns.contains(&c) {
                return Err(field_error(
                    file,
                    format!("features[{j}]"),
                    format!("{name:?}"),
                    "repeated feature",
                ));
            }
            columns.push(c);
        }
        for (field, v) in [
            ("mean", &m.mean),
            ("scale", &m.scale),
            ("weights", &m.weights),
        ] {
            check_per_feature(file, field, v, m.features.len())?;
        }
        if !m.bias.is_finite() {
            return Err(field_error(
                file,
                "bias".into(),
                format!("{}", m.bias),
                "not a finite number",
            ));
        }
        if !(m.l2.is_finite() && m.l2 >= 0.0) {
            return Err(field_error(
                file,
                "l2".into(),
                format!("{}", m.l2),
                "must be finite and ≥ 0",
            ));
        }
        let range = checked_range(m.min, m.max, m.features.len(), file)?;
        Ok(Self {
            features: m.features,
            columns,
            mean: m.mean,
            scale: m.scale,
            range,
            weights: m.weights,
            bias: m.bias,
            l2: m.l2,
            trained_on: m.trained_on,
        })
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// A model from the text of a model file (errors name the file `<string>`).
    pub fn from_json_str(text: &str) -> Result<Self, ModelError> {
        Self::parse(text, Path::new("<string>"))
    }

    fn parse(text: &str, file: &Path) -> Result<Self, ModelError> {
        let m: ModelFile = serde_json::from_str(text).map_err(|source| ModelError::Json {
            file: file.to_path_buf(),
            source,
        })?;
        Self::checked(m, file)
    }

    /// The model file's text: pretty-printed JSON with a final newline, the same bytes for the
    /// same model; every float reads back to the same `f64`.
    pub fn to_json_string(&self) -> String {
        let m = ModelFile {
            format: MODEL_FORMAT.to_string(),
            features: self.features.clone(),
            mean: self.mean.clone(),
            scale: self.scale.clone(),
            min: self.range.as_ref().map(|r| r.min.clone()),
            max: self.range.as_ref().map(|r| r.max.clone()),
            weights: self.weights.clone(),
            bias: self.bias,
            l2: self.l2,
            trained_on: self.trained_on.clone(),
        };
        let mut s = serde_json::to_string_pretty(&m).expect("a model serializes");
        s.push('\n');
        s
    }

    /// Writes [`GraspSuccessModel::to_json_string`] to `path`, atomically
    /// ([`crate::io::output::write_file`]).
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        Ok(crate::io::output::write_file(
            path,
            "the grasp-success model",
            self.to_json_string().as_bytes(),
        )?)
    }

    /// The linear score `bias + Σ_j weights[j] · (x_j − mean[j]) / scale[j]` (log-odds),
    /// each `x_j` clamped to the training range first when the model has one.
    pub fn logit(&self, f: &GraspFeatures) -> f64 {
        let row = feature_row(f);
        let mut z = self.bias;
        for (j, &c) in self.columns.iter().enumerate() {
            let x = match &self.range {
                Some(r) => row[c].clamp(r.min[j], r.max[j]),
                None => row[c],
            };
            z += self.weights[j] * (x - self.mean[j]) / self.scale[j];
        }
        z
    }

    /// The smallest and largest value of each feature over the training attempts, when the
    /// model records them (`min`, `max` in its file).
    pub fn range(&self) -> Option<(&[f64], &[f64])> {
        self.range
            .as_ref()
            .map(|r| (r.min.as_slice(), r.max.as_slice()))
    }

    /// The probability, in `[0, 1]`, that the grasp lifts its item.
    pub fn predict(&self, f: &GraspFeatures) -> f64 {
        sigmoid(self.logit(f))
    }

    /// The feature names, in weight order.
    pub fn features(&self) -> &[String] {
        &self.features
    }

    /// The training set's mean of each feature.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The training set's standard deviation of each feature (1 where it was 0).
    pub fn scale(&self) -> &[f64] {
        &self.scale
    }

    /// The weight of each standardized feature.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The bias (the log-odds at the training set's mean features).
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// The L2 penalty the weights were fitted with.
    pub fn l2(&self) -> f64 {
        self.l2
    }

    /// What the model was fitted on.
    pub fn trained_on(&self) -> &TrainedOn {
        &self.trained_on
    }
}

/// One number per feature in `v` (the file's field `field`), every one finite, and positive for
/// `scale`.
fn check_per_feature(
    file: &Path,
    field: &str,
    v: &[f64],
    features: usize,
) -> Result<(), ModelError> {
    if v.len() != features {
        return Err(field_error(
            file,
            field.into(),
            format!("{} numbers", v.len()),
            &format!("expected one per feature ({features})"),
        ));
    }
    let scale = field == "scale";
    match v
        .iter()
        .position(|&x| !x.is_finite() || (scale && x <= 0.0))
    {
        None => Ok(()),
        Some(j) => Err(field_error(
            file,
            format!("{field}[{j}]"),
            format!("{}", v[j]),
            if scale {
                "a scale must be finite and positive"
            } else {
                "not a finite number"
            },
        )),
    }
}

/// The training range of a model file: both `min` and `max` or neither, one finite number per
/// feature each, `min[j] ≤ max[j]`.
fn checked_range(
    min: Option<Vec<f64>>,
    max: Option<Vec<f64>>,
    features: usize,
    file: &Path,
) -> Result<Option<FeatureRange>, ModelError> {
    let (min, max) = match (min, max) {
        (None, None) => return Ok(None),
        (Some(min), Some(max)) => (min, max),
        (min, _) => {
            let absent = if min.is_none() { "min" } else { "max" };
            return Err(field_error(
                file,
                absent.into(),
                "missing".into(),
                "`min` and `max` come together",
            ));
        }
    };
    check_per_feature(file, "min", &min, features)?;
    check_per_feature(file, "max", &max, features)?;
    if let Some(j) = (0..features).find(|&j| min[j] > max[j]) {
        return Err(field_error(
            file,
            format!("min[{j}]"),
            format!("{}", min[j]),
            &format!("larger than max[{j}] = {}", max[j]),
        ));
    }
    Ok(Some(FeatureRange { min, max }))
}

/// The logistic function `1 / (1 + e^−z)`, computed without overflow for large `|z|`.
pub fn sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        1.0 / (1.0 + (-z).exp())
    } else {
        let e = z.exp();
        e / (1.0 + e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_features() -> GraspFeatures {
        GraspFeatures {
            map_quality: Some(0.7),
            jaw_clearance_m: 0.012,
            chord_width_m: 0.05,
            width_margin_m: 0.03,
            covered_fraction: 0.25,
            higher_neighbours: 1,
            mask_area_m2: 0.004,
            top_height_m: 0.09,
            height_above_jaws_m: 0.03,
            centre_offset_m: 0.004,
            roundness: 0.6,
            valid_depth_fraction: 0.97,
            at_image_border: true,
            repeats_failure: false,
            repeats_unheld_failure: false,
        }
    }

    fn model() -> GraspSuccessModel {
        GraspSuccessModel::new(
            vec!["jaw_clearance_m".into(), "at_image_border".into()],
            vec![0.1 + 0.2, 1.0 / 3.0],
            vec![std::f64::consts::PI, 0.47140452079103173],
            vec![-1.234_567_890_123_456_7e-7, 2.0_f64.sqrt()],
            0.1,
            1e-2,
            TrainedOn {
                attempts: 3,
                successes: 1,
                sources: vec!["a.jsonl".into()],
                command: "fusebot grasp-model fit a.jsonl".into(),
            },
        )
        .unwrap()
    }

    #[test]
    fn json_round_trip_keeps_every_float_bit_for_bit() {
        let m = model();
        let text = m.to_json_string();
        let back = GraspSuccessModel::from_json_str(&text).unwrap();
        assert_eq!(back, m);
        for (a, b) in back.mean().iter().zip(m.mean()) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        for (a, b) in back.weights().iter().zip(m.weights()) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(back.to_json_string(), text, "same model, same bytes");
        assert!(text.starts_with("{\n  \"format\": \"fusebot-grasp-success/1\""));
    }

    #[test]
    fn predict_is_the_logistic_of_the_standardized_sum() {
        let m = model();
        let f = sample_features();
        let z = 0.1
            + m.weights()[0] * (0.012 - m.mean()[0]) / m.scale()[0]
            + m.weights()[1] * (1.0 - m.mean()[1]) / m.scale()[1];
        assert!((m.logit(&f) - z).abs() < 1e-15);
        let p = m.predict(&f);
        assert!((p - 1.0 / (1.0 + (-z).exp())).abs() < 1e-15);
        assert_eq!(sigmoid(800.0), 1.0);
        assert_eq!(sigmoid(-800.0), 0.0);
    }

    fn edited(from: &str, to: &str) -> String {
        let text = model().to_json_string();
        assert!(text.contains(from), "{from} not in {text}");
        text.replacen(from, to, 1)
    }

    fn field_of(text: &str) -> (String, String) {
        match GraspSuccessModel::from_json_str(text) {
            Err(ModelError::Field { field, value, .. }) => (field, value),
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn an_unknown_feature_name_is_named() {
        let (field, value) = field_of(&edited("\"at_image_border\"", "\"jaw_width\""));
        assert_eq!(
            (field.as_str(), value.as_str()),
            ("features[1]", "\"jaw_width\"")
        );
    }

    #[test]
    fn a_wrong_format_is_named() {
        let (field, value) = field_of(&edited("fusebot-grasp-success/1", "fusebot-grasp/9"));
        assert_eq!(field, "format");
        assert!(value.contains("fusebot-grasp/9"));
    }

    #[test]
    fn lengths_that_disagree_are_named() {
        let text = model().to_json_string();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["scale"] = serde_json::json!([1.0]);
        let (field, value) = field_of(&v.to_string());
        assert_eq!((field.as_str(), value.as_str()), ("scale", "1 numbers"));
        v["scale"] = serde_json::json!([1.0, 0.0]);
        let (field, value) = field_of(&v.to_string());
        assert_eq!((field.as_str(), value.as_str()), ("scale[1]", "0"));
    }

    #[test]
    fn a_range_clamps_the_inputs_and_reads_back() {
        let plain = model();
        let ranged = model()
            .with_range(vec![-0.01, 0.0], vec![0.005, 1.0])
            .unwrap();
        let f = sample_features();
        // Clearance 0.012 is above the range's 0.005: read as 0.005.
        let clamped = GraspFeatures {
            jaw_clearance_m: 0.005,
            ..f
        };
        assert_eq!(ranged.logit(&f), plain.logit(&clamped));
        assert_ne!(ranged.logit(&f), plain.logit(&f));
        // Inside the range nothing changes.
        let inside = GraspFeatures {
            jaw_clearance_m: 0.001,
            ..f
        };
        assert_eq!(ranged.logit(&inside), plain.logit(&inside));
        let text = ranged.to_json_string();
        assert!(
            text.contains("\"min\"") && text.contains("\"max\""),
            "{text}"
        );
        assert_eq!(GraspSuccessModel::from_json_str(&text).unwrap(), ranged);
        assert_eq!(ranged.range(), Some((&[-0.01, 0.0][..], &[0.005, 1.0][..])));
        // A file without a range (fitted before ranges were kept) reads as one without.
        assert!(!plain.to_json_string().contains("\"min\""));
        assert_eq!(plain.range(), None);
    }

    #[test]
    fn a_bad_range_is_named() {
        let ranged = model()
            .with_range(vec![-0.01, 0.0], vec![0.005, 1.0])
            .unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&ranged.to_json_string()).unwrap();
        let mut no_max = v.clone();
        no_max.as_object_mut().unwrap().remove("max");
        assert_eq!(
            field_of(&no_max.to_string()),
            ("max".into(), "missing".into())
        );
        v["min"] = serde_json::json!([0.01, 0.0]);
        assert_eq!(field_of(&v.to_string()), ("min[0]".into(), "0.01".into()));
        v["min"] = serde_json::json!([0.0]);
        assert_eq!(field_of(&v.to_string()), ("min".into(), "1 numbers".into()));
        assert!(matches!(
            model().with_range(vec![0.0, 2.0], vec![1.0, 1.0]),
            Err(ModelError::Field { field, .. }) if field == "min[1]"
        ));
    }

    #[test]
    fn non_finite_numbers_are_refused() {
        // JSON has no NaN; an overflowing literal is a parse error naming the position.
        let text = edited("\"bias\": 0.1", "\"bias\": 1e400");
        assert!(matches!(
            GraspSuccessModel::from_json_str(&text),
            Err(ModelError::Json { .. })
        ));
        let parts = GraspSuccessModel::new(
            vec!["roundness".into()],
            vec![f64::NAN],
            vec![1.0],
            vec![0.0],
            0.0,
            0.0,
            model().trained_on().clone(),
        );
        match parts {
            Err(ModelError::Field { field, value, .. }) => {
                assert_eq!((field.as_str(), value.as_str()), ("mean[0]", "NaN"))
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn load_names_the_file() {
        let dir = std::env::temp_dir().join(format!("fusebot-gsm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.json");
        std::fs::write(&path, edited("\"l2\": 0.01", "\"l2\": -1.0")).unwrap();
        let err = GraspSuccessModel::load(&path).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("bad.json") && msg.contains("`l2`") && msg.contains("-1"),
            "{msg}"
        );
        let missing = GraspSuccessModel::load(&dir.join("none.json")).unwrap_err();
        assert!(matches!(missing, ModelError::Io { .. }));
        let good = dir.join("good.json");
        model().save(&good).unwrap();
        assert_eq!(GraspSuccessModel::load(&good).unwrap(), model());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
