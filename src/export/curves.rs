//! ARKit curves of a clip as the files engines and retargeting tools read: NVIDIA Audio2Face's
//! blendshape JSON and Epic's Live Link Face CSV (blendshapes.md section 2). The weights come
//! from `blendshape` (through the FAP table, or solved on a rig); head and eye angles straight
//! from FAPs 23-26 and 48-50.

use std::fmt::Write as _;

use crate::blendshape::arkit::{ARKIT_NAMES, pascal_case};
use crate::mpeg4::FapFrame;
use crate::mpeg4::fapu::AU_RAD;

/// Curves ready to write: one row of weights per frame, in `names`' order.
pub struct Curves<'a> {
    /// Shape names, one per column.
    pub names: &'a [&'a str],
    /// Frames per second.
    pub fps: f64,
    /// Weights per frame.
    pub weights: &'a [Vec<f32>],
}

/// Audio2Face's blendshape JSON (`exportFps`, `trackPath`, `numPoses`, `numFrames`,
/// `facsNames`, `weightMat`); `track` names the audio the curves go with.
pub fn a2f_json(curves: &Curves<'_>, track: &str) -> String {
    let doc = serde_json::json!({
        "exportFps": curves.fps,
        "trackPath": track,
        "numPoses": curves.names.len(),
        "numFrames": curves.weights.len(),
        "facsNames": curves.names,
        "weightMat": curves.weights,
    });
    let mut text = doc.to_string();
    text.push('\n');
    text
}

/// Live Link Face's timecode of frame `i`: `HH:MM:SS:FF.mmm`, frames within the second, then
/// the sub-frame in thousandths.
fn timecode(i: usize, fps: f64) -> String {
    let rate = fps.round().max(1.0) as usize;
    let whole = i / rate;
    let (h, m, s, f) = (whole / 3600, whole / 60 % 60, whole % 60, i % rate);
    format!("{h:02}:{m:02}:{s:02}:{f:02}.000")
}

/// Epic's Live Link Face CSV: the 52 ARKit curves in ARKit's order (their names in
/// PascalCase), then head yaw, pitch, roll and each eye's yaw, pitch, roll, in radians (yaw
/// positive to the face's left, pitch positive down, roll positive to the face's right, as
/// MPEG-4 has them). `weights` must be in ARKit's order.
pub fn live_link_csv(fps: f64, weights: &[Vec<f32>], frames: &[FapFrame]) -> String {
    let mut out = String::from("Timecode,BlendShapeCount");
    for name in ARKIT_NAMES {
        out.push(',');
        out.push_str(&pascal_case(name));
    }
    out.push_str(
        ",HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll\n",
    );
    for (i, (w, f)) in weights.iter().zip(frames).enumerate() {
        let _ = write!(out, "{},{}", timecode(i, fps), ARKIT_NAMES.len() + 9);
        for x in w {
            let _ = write!(out, ",{x:.6}");
        }
        let angle = |fap: usize| f.values[fap] * AU_RAD;
        for a in [angle(48), angle(47), angle(49), angle(22), angle(24), 0.0, angle(23), angle(25), 0.0] {
            let _ = write!(out, ",{a:.6}");
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timecodes_count_frames_within_each_second() {
        assert_eq!(timecode(0, 25.0), "00:00:00:00.000");
        assert_eq!(timecode(26, 25.0), "00:00:01:01.000");
        assert_eq!(timecode(25 * 3661, 25.0), "01:01:01:00.000");
    }

    #[test]
    fn the_csv_has_61_columns_after_the_timecode() {
        let frames = vec![FapFrame::NEUTRAL; 2];
        let weights = vec![vec![0.0; 52]; 2];
        let text = live_link_csv(30.0, &weights, &frames);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,"));
        for l in &lines {
            assert_eq!(l.split(',').count(), 2 + 61, "{l}");
        }
        assert!(lines[1].starts_with("00:00:00:00.000,61,"));
    }

    #[test]
    fn the_a2f_json_has_its_fields() {
        let names = ["jawOpen", "eyeBlinkLeft"];
        let weights = vec![vec![0.5, 0.0], vec![0.25, 1.0]];
        let text = a2f_json(&Curves { names: &names, fps: 30.0, weights: &weights }, "speech.wav");
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["numPoses"], 2);
        assert_eq!(v["numFrames"], 2);
        assert_eq!(v["facsNames"][1], "eyeBlinkLeft");
        assert_eq!(v["weightMat"][1][1], 1.0);
        assert_eq!(v["exportFps"], 30.0);
    }
}
