//! The Khronos glTF-Validator (npm `gltf-validator`, installed under tools/gltf-check by
//! scripts/test) run on GLB files: every one must have no error and no warning.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::path::Path;

/// Validates `paths`, failing the test on any error or warning (or a missing validator).
pub fn validate(paths: &[&Path]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/gltf-check");
    assert!(
        dir.join("node_modules/gltf-validator").exists(),
        "the Khronos glTF-Validator is not installed: run scripts/test, or `npm ci` in {}",
        dir.display()
    );
    let out = std::process::Command::new("node").arg(dir.join("validate.mjs")).args(paths).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "glTF-Validator:\n{text}{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(text.matches(": 0 errors, 0 warnings").count(), paths.len(), "{text}");
}
