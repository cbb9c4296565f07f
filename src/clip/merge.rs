//! Three-way merge of clips. The script editor's text is written from one revision of the clip
//! (the base); while the user types an invalid text, the clip may be edited elsewhere (theirs).
//! When the text becomes valid again (ours) both changes are kept where they touch different
//! values, and a value both changed differently is a conflict to ask about, never a silent
//! overwrite. The merge walks the clip's serde form, so every field, present and future, is
//! covered.

use serde_json::Value;

use super::model::Clip;
use super::validate::{PathPart, path_label};

/// Why two edits of one base do not merge.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MergeError {
    /// Both sides changed one value differently.
    #[error("both the script and the clip changed {path}")]
    Conflict {
        /// Where, counted from 1: `episode 3, intensity`.
        path: String,
    },
    /// The merged value is not a valid clip (or a clip did not serialise).
    #[error("the merged clip is not valid: {0}")]
    Invalid(String),
}

/// Merges `ours` and `theirs`, two edits of `base`.
pub fn merge_clips(base: &Clip, ours: &Clip, theirs: &Clip) -> Result<Clip, MergeError> {
    let value = |c: &Clip| serde_json::to_value(c).map_err(|e| MergeError::Invalid(e.to_string()));
    let merged = merge_values(&value(base)?, &value(ours)?, &value(theirs)?, &mut Vec::new())?;
    serde_json::from_value(merged).map_err(|e| MergeError::Invalid(e.to_string()))
}

fn merge_values(base: &Value, ours: &Value, theirs: &Value, path: &mut Vec<PathPart>) -> Result<Value, MergeError> {
    if ours == base || ours == theirs {
        return Ok(theirs.clone());
    }
    if theirs == base {
        return Ok(ours.clone());
    }
    let conflict = |path: &[PathPart]| MergeError::Conflict {
        path: if path.is_empty() { "the clip".into() } else { path_label(path) },
    };
    match (base, ours, theirs) {
        (Value::Object(b), Value::Object(o), Value::Object(t)) => {
            let mut keys: Vec<&String> = b.keys().chain(o.keys()).chain(t.keys()).collect();
            keys.sort();
            keys.dedup();
            let mut out = serde_json::Map::new();
            for key in keys {
                let get = |m: &serde_json::Map<String, Value>| m.get(key).cloned().unwrap_or(Value::Null);
                path.push(PathPart::Key(key.clone()));
                let v = merge_values(&get(b), &get(o), &get(t), path)?;
                path.pop();
                if !v.is_null() {
                    out.insert(key.clone(), v);
                }
            }
            Ok(Value::Object(out))
        }
        (Value::Array(b), Value::Array(o), Value::Array(t)) => {
            merge_arrays(b, o, t, path).unwrap_or_else(|| Err(conflict(path)))
        }
        _ => Err(conflict(path)),
    }
}

/// Lists merge element by element where both kept the base's length, and where one side only
/// appended: the other side's changes to the shared elements, then the appended ones.
fn merge_arrays(b: &[Value], o: &[Value], t: &[Value], path: &mut Vec<PathPart>) -> Option<Result<Value, MergeError>> {
    let mut shared = |n: usize, extra: &[Value]| -> Result<Value, MergeError> {
        let mut out = Vec::with_capacity(n + extra.len());
        for i in 0..n {
            path.push(PathPart::Index(i));
            let v = merge_values(&b[i], &o[i], &t[i], path);
            path.pop();
            out.push(v?);
        }
        out.extend_from_slice(extra);
        Ok(Value::Array(out))
    };
    let n = b.len();
    if o.len() == n && t.len() == n {
        Some(shared(n, &[]))
    } else if o.len() == n && t.len() > n {
        Some(shared(n, &t[n..]))
    } else if t.len() == n && o.len() > n {
        Some(shared(n, &o[n..]))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::model::{EmotionSpec, Episode};

    fn clip_with(episodes: usize) -> Clip {
        let mut c = Clip::new(25.0);
        for i in 0..episodes {
            c.episodes.push(Episode::at(EmotionSpec::Named("joy".into()), i as f64, 0.2, 1.0, 0.3));
        }
        c
    }

    #[test]
    fn changes_to_different_values_are_both_kept() {
        let base = clip_with(2);
        let mut ours = base.clone();
        ours.name = "renamed".into();
        ours.episodes[0].intensity = 0.5;
        let mut theirs = base.clone();
        theirs.episodes[1].emotion = EmotionSpec::Named("fear".into());
        theirs.episodes.push(Episode::at(EmotionSpec::Named("trust".into()), 9.0, 0.2, 1.0, 0.3));
        let merged = merge_clips(&base, &ours, &theirs).unwrap();
        assert_eq!(merged.name, "renamed");
        assert_eq!(merged.episodes.len(), 3);
        assert_eq!(merged.episodes[0].intensity, 0.5);
        assert_eq!(merged.episodes[1].emotion, EmotionSpec::Named("fear".into()));
        assert_eq!(merged.episodes[2].start_secs, Some(9.0));
        // Symmetric where nothing conflicts.
        assert_eq!(merge_clips(&base, &theirs, &ours).unwrap(), merged);
        // An unchanged side gives the other.
        assert_eq!(merge_clips(&base, &base, &theirs).unwrap(), theirs);
        assert_eq!(merge_clips(&base, &ours, &base).unwrap(), ours);
    }

    #[test]
    fn one_value_changed_two_ways_is_a_conflict_that_names_it() {
        let base = clip_with(2);
        let (mut ours, mut theirs) = (base.clone(), base.clone());
        ours.episodes[1].intensity = 0.5;
        theirs.episodes[1].intensity = 1.5;
        let err = merge_clips(&base, &ours, &theirs).unwrap_err();
        assert_eq!(err, MergeError::Conflict { path: "episode 2, intensity".into() });
        // Both removing and adding episodes: no guess at which is which.
        let (mut ours, mut theirs) = (base.clone(), base.clone());
        ours.episodes.remove(0);
        theirs.episodes.push(Episode::at(EmotionSpec::Named("trust".into()), 9.0, 0.2, 1.0, 0.3));
        assert!(matches!(merge_clips(&base, &ours, &theirs), Err(MergeError::Conflict { .. })));
        // The same change on both sides is no conflict.
        let (mut ours, mut theirs) = (base.clone(), base.clone());
        ours.fps = 30.0;
        theirs.fps = 30.0;
        assert_eq!(merge_clips(&base, &ours, &theirs).unwrap().fps, 30.0);
    }
}
