//! The localized-tags document `tags.json`:
//! `{"tags": [{"epc", "position": [x, y, z], "covariance"?, "reads"?, "residual_rms_m"?,
//! "method"?}], "unlocalized": [{"epc", "reason"}]}` (world frame, metres, m²).

use super::error::{ScanError, read_text, write_bytes};
use super::fields::{Doc, as_finite, parse_json};
use crate::catalog::Epc;
use crate::rf::TagEstimate;
use nalgebra::{Matrix3, Point3};
use serde_json::{Value, json};
use std::path::Path;

/// One localized tag with what the localizer reports about it.
#[derive(Debug, Clone, PartialEq)]
pub struct TagRecord {
    /// The estimate the mapping uses.
    pub estimate: TagEstimate,
    /// How many reads the solution used.
    pub reads: Option<usize>,
    /// RMS residual of the fit, metres.
    pub residual_rms_m: Option<f64>,
    /// Which localizer produced it (`"range"`, `"phase"`, …).
    pub method: Option<String>,
}

/// A tag that was read but not localized, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct UnlocalizedTag {
    /// The tag's EPC.
    pub epc: Epc,
    /// Why no position was given.
    pub reason: String,
}

/// The contents of `tags.json`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TagDocument {
    /// Localized tags.
    pub tags: Vec<TagRecord>,
    /// Tags that were read but could not be localized.
    pub unlocalized: Vec<UnlocalizedTag>,
}

impl TagDocument {
    /// The estimates, for the mapping.
    pub fn estimates(&self) -> Vec<TagEstimate> {
        self.tags.iter().map(|t| t.estimate.clone()).collect()
    }
}

/// Reads `tags.json`.
pub fn read_tags(path: &Path) -> Result<TagDocument, ScanError> {
    parse_tags(path, &read_text(path, "localized tags")?)
}

/// Parses the text of a `tags.json`; `path` names the file in errors only.
pub fn parse_tags(path: &Path, text: &str) -> Result<TagDocument, ScanError> {
    tags_from_value(path, &parse_json(path, text)?)
}

fn tags_from_value(path: &Path, value: &Value) -> Result<TagDocument, ScanError> {
    let doc = Doc::new(path, value);
    let list = |key: &str| -> Result<Vec<Value>, ScanError> {
        match doc.get(key) {
            None => Ok(Vec::new()),
            Some(Value::Array(a)) => Ok(a.clone()),
            Some(v) => Err(doc.err(key, v, "expected an array")),
        }
    };
    let mut out = TagDocument::default();
    for (i, t) in list("tags")?.iter().enumerate() {
        let at = |field: &str| format!("tags[{i}].{field}");
        let sub = Doc::new(path, t);
        let rename = |e: ScanError| e.within(&format!("tags[{i}]"));
        let epc = Epc(sub.str("epc").map_err(rename)?.to_owned());
        let p = sub.array::<3>("position").map_err(rename)?;
        let covariance = match sub.get("covariance") {
            None => None,
            Some(c) => Some(matrix3(c).ok_or_else(|| {
                ScanError::field(
                    path,
                    at("covariance"),
                    c,
                    "expected a 3×3 array of finite numbers",
                )
            })?),
        };
        let reads = if sub.get("reads").is_some() {
            Some(sub.usize("reads").map_err(rename)?)
        } else {
            None
        };
        let residual_rms_m = if sub.get("residual_rms_m").is_some() {
            Some(sub.f64("residual_rms_m").map_err(rename)?)
        } else {
            None
        };
        let method = sub.str_opt("method").map_err(rename)?.map(str::to_owned);
        out.tags.push(TagRecord {
            estimate: TagEstimate {
                epc,
                position: Point3::from(p),
                covariance,
            },
            reads,
            residual_rms_m,
            method,
        });
    }
    for (i, t) in list("unlocalized")?.iter().enumerate() {
        let sub = Doc::new(path, t);
        let rename = |e: ScanError| e.within(&format!("unlocalized[{i}]"));
        let epc = Epc(sub.str("epc").map_err(rename)?.to_owned());
        let reason = sub
            .str_opt("reason")
            .map_err(rename)?
            .unwrap_or("")
            .to_owned();
        out.unlocalized.push(UnlocalizedTag { epc, reason });
    }
    Ok(out)
}

fn matrix3(v: &Value) -> Option<Matrix3<f64>> {
    let rows = v.as_array().filter(|r| r.len() == 3)?;
    let mut m = Matrix3::zeros();
    for (r, row) in rows.iter().enumerate() {
        let row = row.as_array().filter(|c| c.len() == 3)?;
        for (c, e) in row.iter().enumerate() {
            m[(r, c)] = as_finite(e)?;
        }
    }
    Some(m)
}

/// The JSON of a tags document.
pub fn tags_to_value(doc: &TagDocument) -> Value {
    let tags: Vec<Value> = doc
        .tags
        .iter()
        .map(|t| {
            let p = t.estimate.position;
            let mut o = json!({"epc": t.estimate.epc.0, "position": [p.x, p.y, p.z]});
            if let Some(c) = t.estimate.covariance {
                o["covariance"] = json!(
                    (0..3)
                        .map(|r| (0..3).map(|k| c[(r, k)]).collect::<Vec<_>>())
                        .collect::<Vec<_>>()
                );
            }
            if let Some(n) = t.reads {
                o["reads"] = json!(n);
            }
            if let Some(r) = t.residual_rms_m {
                o["residual_rms_m"] = json!(r);
            }
            if let Some(m) = &t.method {
                o["method"] = json!(m);
            }
            o
        })
        .collect();
    let unlocalized: Vec<Value> = doc
        .unlocalized
        .iter()
        .map(|u| json!({"epc": u.epc.0, "reason": u.reason}))
        .collect();
    json!({"tags": tags, "unlocalized": unlocalized})
}

/// The text of `tags.json`, as [`write_tags`] writes it.
pub fn tags_json(doc: &TagDocument) -> String {
    serde_json::to_string_pretty(&tags_to_value(doc)).expect("json")
}

/// Writes `tags.json`.
pub fn write_tags(path: &Path, doc: &TagDocument) -> Result<(), ScanError> {
    write_bytes(path, tags_json(doc).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips() {
        let doc = TagDocument {
            tags: vec![TagRecord {
                estimate: TagEstimate {
                    epc: Epc("E1".into()),
                    position: Point3::new(0.1, 0.2, 0.05),
                    covariance: Some(Matrix3::identity() * 1e-4),
                },
                reads: Some(50),
                residual_rms_m: Some(0.012),
                method: Some("range".into()),
            }],
            unlocalized: vec![UnlocalizedTag {
                epc: Epc("E2".into()),
                reason: "too few reads".into(),
            }],
        };
        let back = tags_from_value(Path::new("tags.json"), &tags_to_value(&doc)).unwrap();
        assert_eq!(back, doc);
    }

    #[test]
    fn written_floats_read_back_bit_for_bit() {
        // Found by the tags_json fuzz target: serde_json's default parser read
        // "1.0000733142909635" as 1.0000733142909637.
        let doc = TagDocument {
            tags: vec![TagRecord {
                estimate: TagEstimate {
                    epc: Epc("E200001".into()),
                    position: Point3::new(1.0000733142909635, 0.0460200548170419, 0.124),
                    covariance: None,
                },
                reads: None,
                residual_rms_m: Some(0.014776320638914476),
                method: None,
            }],
            unlocalized: Vec::new(),
        };
        let back = parse_tags(Path::new("tags.json"), &tags_json(&doc)).unwrap();
        assert_eq!(
            back.tags[0].estimate.position.x.to_bits(),
            1.0000733142909635f64.to_bits()
        );
        assert_eq!(back, doc);
    }

    #[test]
    fn bad_position_is_named() {
        let v = json!({"tags": [{"epc": "A", "position": [0, 1]}]});
        let err = tags_from_value(Path::new("tags.json"), &v)
            .unwrap_err()
            .to_string();
        assert!(err.contains("tags[0].position"), "{err}");
    }
}
