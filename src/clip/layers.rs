//! Channel layers: the animator's hand on top of the synthesis. A layer has a name, a mode
//! (additive, or override with an ease in and out), a weight (itself keyable), mute and solo,
//! and keyed curves on channels: any of the 68 FAPs by its standard name (`open_jaw`,
//! `raise_l_i_eyebrow`, `head_yaw`; values in FAPU as the standard defines them) or the gaze of
//! both eyes (`gaze_yaw`, `gaze_pitch`). This module owns the authored form and its edits;
//! `synth::layers` evaluates it.

use crate::mpeg4::FapId;
use serde::{Deserialize, Serialize};

fn default_weight() -> f64 {
    1.0
}
fn default_blend() -> f64 {
    0.1
}
fn is_false(b: &bool) -> bool {
    !*b
}
fn is_default_blend(b: &f64) -> bool {
    *b == default_blend()
}
fn is_one(w: &f64) -> bool {
    *w == 1.0
}

/// How a layer combines with what lies under it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LayerMode {
    /// Added to the value below, times the layer's weight.
    #[default]
    Additive,
    /// Replaces the value below from a channel's first key to its last (eased in and out over
    /// the layer's blend time), times the weight; the value below shows outside that.
    Override,
}

impl LayerMode {
    /// The script's word for it.
    pub fn name(self) -> &'static str {
        match self {
            LayerMode::Additive => "additive",
            LayerMode::Override => "override",
        }
    }
}

/// How a curve runs from a key to the next one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Interp {
    /// Holds the key's value until the next key.
    Constant,
    /// A straight line to the next key.
    Linear,
    /// A cubic Bezier through the key's right handle and the next key's left handle.
    Bezier,
    /// A smooth curve through the keys that never overshoots them (monotone cubic).
    #[default]
    Auto,
}

impl Interp {
    /// Every interpolation, by its script word.
    pub const ALL: [Interp; 4] = [Interp::Constant, Interp::Linear, Interp::Bezier, Interp::Auto];

    /// The script's word for it.
    pub fn name(self) -> &'static str {
        match self {
            Interp::Constant => "constant",
            Interp::Linear => "linear",
            Interp::Bezier => "bezier",
            Interp::Auto => "auto",
        }
    }

    /// The interpolation a word names.
    pub fn from_name(name: &str) -> Option<Interp> {
        Interp::ALL.into_iter().find(|i| i.name() == name)
    }
}

/// One key of a curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Key {
    /// When.
    pub time_secs: f64,
    /// The value: FAPU for a FAP channel, 0..1 for a layer's weight.
    pub value: f64,
    /// How the curve runs from this key to the next.
    #[serde(default)]
    pub interp: Interp,
    /// Bezier handle before the key: (seconds, value) from the key; a third of the way to the
    /// previous key, flat, when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<[f64; 2]>,
    /// Bezier handle after the key, likewise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right: Option<[f64; 2]>,
}

impl Key {
    /// A key with the default (auto) interpolation and no handles.
    pub fn new(time_secs: f64, value: f64) -> Key {
        Key { time_secs, value, interp: Interp::default(), left: None, right: None }
    }
}

/// A keyed curve on one channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Curve {
    /// The channel: a FAP's standard name (`open_jaw`), `gaze_yaw` or `gaze_pitch`.
    pub channel: String,
    /// The keys, in time order, at most one per time.
    pub keys: Vec<Key>,
}

/// One channel layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layer {
    /// Its name, unique in the clip.
    pub name: String,
    /// Additive (the default) or override.
    #[serde(default)]
    pub mode: LayerMode,
    /// How much of it shows, 0..=1, when its weight is not keyed.
    #[serde(default = "default_weight", skip_serializing_if = "is_one")]
    pub weight: f64,
    /// The weight over time (0..=1); when given, it replaces `weight`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub weight_keys: Vec<Key>,
    /// An override layer's ease in before a channel's first key and out after its last.
    #[serde(default = "default_blend", skip_serializing_if = "is_default_blend")]
    pub blend_secs: f64,
    /// Left out of the face.
    #[serde(default, skip_serializing_if = "is_false")]
    pub mute: bool,
    /// When any layer is soloed, only soloed layers show.
    #[serde(default, skip_serializing_if = "is_false")]
    pub solo: bool,
    /// Its keyed curves, one per channel.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curves: Vec<Curve>,
}

impl Layer {
    /// A new layer: additive, weight 1, unmuted, no curves.
    pub fn new(name: &str) -> Layer {
        Layer {
            name: name.to_string(),
            mode: LayerMode::Additive,
            weight: 1.0,
            weight_keys: Vec::new(),
            blend_secs: default_blend(),
            mute: false,
            solo: false,
            curves: Vec::new(),
        }
    }

    /// Adds a key, or moves the key already at that time on that channel to the new value.
    pub fn set_key(&mut self, channel: &str, key: Key) {
        let curve = match self.curves.iter().position(|c| c.channel == channel) {
            Some(i) => &mut self.curves[i],
            None => {
                self.curves.push(Curve { channel: channel.to_string(), keys: Vec::new() });
                let last = self.curves.len() - 1;
                &mut self.curves[last]
            }
        };
        match curve.keys.iter().position(|k| same_time(k.time_secs, key.time_secs)) {
            Some(i) => curve.keys[i] = key,
            None => {
                let at = curve.keys.partition_point(|k| k.time_secs < key.time_secs);
                curve.keys.insert(at, key);
            }
        }
    }

    /// Removes the key at `time_secs` on `channel` (a channel left with no key goes too);
    /// whether there was one.
    pub fn remove_key(&mut self, channel: &str, time_secs: f64) -> bool {
        let Some(c) = self.curves.iter().position(|c| c.channel == channel) else { return false };
        let Some(k) = self.curves[c].keys.iter().position(|k| same_time(k.time_secs, time_secs)) else {
            return false;
        };
        self.curves[c].keys.remove(k);
        if self.curves[c].keys.is_empty() {
            self.curves.remove(c);
        }
        true
    }
}

/// One key of a layer, named by its channel and its time (a curve has one key a time): what the
/// timeline's curve editor selects, copies and moves.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyRef {
    /// The key's channel.
    pub channel: String,
    /// Its time.
    pub time_secs: f64,
}

impl Layer {
    /// The curve on a channel.
    pub fn curve(&self, channel: &str) -> Option<&Curve> {
        self.curves.iter().find(|c| c.channel == channel)
    }

    /// The key a reference names.
    pub fn key(&self, at: &KeyRef) -> Option<&Key> {
        self.curve(&at.channel)?.keys.iter().find(|k| same_time(k.time_secs, at.time_secs))
    }

    /// The layer with the keys `from` taken out and the keys `to` put in (a key put where an
    /// unmoved one stands takes its place, as a moved key does in Blender's and Maya's curve
    /// editors); curves keep their order and a curve left with no key goes. `None` when two
    /// of the new keys fall at one time on one channel (a scale to nothing): the gesture keeps
    /// its last good state rather than losing a key.
    pub fn with_keys_replaced(&self, from: &[KeyRef], to: &[(String, Key)]) -> Option<Layer> {
        for (i, (channel, key)) in to.iter().enumerate() {
            if to[..i].iter().any(|(c, k)| c == channel && same_time(k.time_secs, key.time_secs)) {
                return None;
            }
        }
        let mut layer = self.clone();
        for r in from {
            if let Some(curve) = layer.curves.iter_mut().find(|c| c.channel == r.channel) {
                curve.keys.retain(|k| !same_time(k.time_secs, r.time_secs));
            }
        }
        for (channel, key) in to {
            layer.set_key(channel, key.clone());
        }
        layer.curves.retain(|c| !c.keys.is_empty());
        Some(layer)
    }
}

/// The channels of `layers` a face does not move, as "layer 'NAME': CHANNEL" (`moved`: per FAP
/// index, whether the face moves it); a channel moves when any of the FAPs it drives does.
pub fn channels_not_moved(layers: &[Layer], moved: &[bool]) -> Vec<String> {
    let mut out = Vec::new();
    for layer in layers {
        for curve in &layer.curves {
            let Some(channel) = Channel::parse(&curve.channel) else { continue };
            if !channel.faps().iter().any(|f| moved.get(f.index()).copied().unwrap_or(false)) {
                out.push(format!("layer '{}': {}", layer.name, curve.channel));
            }
        }
    }
    out
}

/// A name no layer of `layers` has: "Layer 1", or the next free number.
pub fn new_layer_name(layers: &[Layer]) -> String {
    (1..).map(|n| format!("Layer {n}")).find(|n| !layers.iter().any(|l| l.name == *n)).unwrap_or_default()
}

/// Copied keys as the system clipboard carries them: curves as a layer writes them, under
/// their own key, so they paste into another clip or another window.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct KeysText {
    dynafex_keys: Vec<Curve>,
}

/// Copied keys (their channel, and their time from the first) as clipboard text.
pub fn keys_to_text(keys: &[(String, Key)]) -> String {
    let mut curves: Vec<Curve> = Vec::new();
    for (channel, key) in keys {
        match curves.iter_mut().find(|c| c.channel == *channel) {
            Some(c) => c.keys.push(key.clone()),
            None => curves.push(Curve { channel: channel.clone(), keys: vec![key.clone()] }),
        }
    }
    toml::to_string(&KeysText { dynafex_keys: curves }).unwrap_or_default()
}

/// The keys clipboard text carries; `None` for any other text, or keys that name no channel or
/// have a time or value that is not a finite number.
pub fn keys_from_text(text: &str) -> Option<Vec<(String, Key)>> {
    let parsed: KeysText = toml::from_str(text).ok()?;
    let keys: Vec<(String, Key)> =
        parsed.dynafex_keys.into_iter().flat_map(|c| c.keys.into_iter().map(move |k| (c.channel.clone(), k))).collect();
    let fine = |(c, k): &(String, Key)| {
        Channel::parse(c).is_some() && k.time_secs.is_finite() && k.time_secs >= 0.0 && k.value.is_finite()
    };
    (!keys.is_empty() && keys.iter().all(fine)).then_some(keys)
}

/// How strongly speech is articulated, JALI's two axes: the jaw's and the lips' share of each
/// viseme, from 0 (mumbled) through 1 (as synthesised) to past 1 (hyper-articulated), for the
/// whole clip or keyed over time (a softer jaw on a whispered line). Emotion keeps its own mouth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Articulation {
    /// The jaw's share (open_jaw, thrust_jaw, shift_jaw) when not keyed.
    #[serde(default = "default_weight")]
    pub jaw: f64,
    /// The lips' share (every other mouth FAP) when not keyed.
    #[serde(default = "default_weight")]
    pub lips: f64,
    /// The jaw's share over time; when given, it replaces `jaw`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub jaw_keys: Vec<Key>,
    /// The lips' share over time; when given, it replaces `lips`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lips_keys: Vec<Key>,
}

impl Default for Articulation {
    fn default() -> Self {
        Articulation { jaw: 1.0, lips: 1.0, jaw_keys: Vec::new(), lips_keys: Vec::new() }
    }
}

impl Articulation {
    /// The largest share a clip may ask for.
    pub const MAX: f64 = 3.0;

    /// Whether it leaves speech as synthesised.
    pub fn is_default(&self) -> bool {
        *self == Articulation::default()
    }
}

/// Two key times closer than a microsecond are one time.
pub fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-6
}

/// What a channel name drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// One FAP.
    Fap(FapId),
    /// Both eyes' yaw (FAPs 23 and 24) together.
    GazeYaw,
    /// Both eyes' pitch (FAPs 25 and 26) together.
    GazePitch,
}

impl Channel {
    /// The channel a name means: a FAP's standard name (`open_jaw`) or number (`fap3`),
    /// `gaze_yaw` or `gaze_pitch`.
    pub fn parse(name: &str) -> Option<Channel> {
        match name {
            "gaze_yaw" => Some(Channel::GazeYaw),
            "gaze_pitch" => Some(Channel::GazePitch),
            _ => FapId::from_name(name)
                .or_else(|| name.strip_prefix("fap").and_then(|n| n.parse().ok()).and_then(FapId::new))
                .filter(|f| !f.is_high_level())
                .map(Channel::Fap),
        }
    }

    /// The FAPs it drives.
    pub fn faps(self) -> Vec<FapId> {
        let fap = |n| FapId::new(n).into_iter();
        match self {
            Channel::Fap(f) => vec![f],
            Channel::GazeYaw => fap(23).chain(fap(24)).collect(),
            Channel::GazePitch => fap(25).chain(fap(26)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_set_in_time_order_moved_in_place_and_removed() {
        let mut layer = Layer::new("hand");
        layer.set_key("open_jaw", Key::new(1.0, 100.0));
        layer.set_key("open_jaw", Key::new(0.5, 50.0));
        layer.set_key("open_jaw", Key::new(1.0, -20.0));
        let times: Vec<(f64, f64)> = layer.curves[0].keys.iter().map(|k| (k.time_secs, k.value)).collect();
        assert_eq!(times, vec![(0.5, 50.0), (1.0, -20.0)], "a key at the same time moves");
        assert!(layer.remove_key("open_jaw", 0.5));
        assert!(!layer.remove_key("open_jaw", 0.7));
        assert!(layer.remove_key("open_jaw", 1.0));
        assert!(layer.curves.is_empty(), "a channel with no key left goes");
    }

    #[test]
    fn replaced_keys_move_together_take_an_unmoved_key_s_place_and_never_merge_among_themselves() {
        let mut layer = Layer::new("hand");
        for (t, v) in [(0.0, 0.0), (0.5, 10.0), (1.0, 20.0)] {
            layer.set_key("open_jaw", Key::new(t, v));
        }
        layer.set_key("raise_l_i_eyebrow", Key::new(0.5, 5.0));
        let at = |c: &str, t| KeyRef { channel: c.into(), time_secs: t };
        // Move the first jaw key onto the second: it takes its place.
        let moved = layer.with_keys_replaced(&[at("open_jaw", 0.0)], &[("open_jaw".into(), Key::new(0.5, 7.0))]);
        let jaw: Vec<(f64, f64)> = moved
            .as_ref()
            .map(|l| l.curves[0].keys.iter().map(|k| (k.time_secs, k.value)).collect())
            .unwrap_or_default();
        assert_eq!(jaw, vec![(0.5, 7.0), (1.0, 20.0)]);
        // Two moved keys at one time: refused.
        let both = [at("open_jaw", 0.0), at("open_jaw", 1.0)];
        let onto_one = [("open_jaw".to_string(), Key::new(0.2, 1.0)), ("open_jaw".to_string(), Key::new(0.2, 2.0))];
        assert_eq!(layer.with_keys_replaced(&both, &onto_one), None);
        // Taking every key of the first curve away drops it; the other curve stays first.
        let all = [at("open_jaw", 0.0), at("open_jaw", 0.5), at("open_jaw", 1.0)];
        let gone = layer.with_keys_replaced(&all, &[]);
        assert_eq!(
            gone.map(|l| l.curves.iter().map(|c| c.channel.clone()).collect::<Vec<_>>()),
            Some(vec!["raise_l_i_eyebrow".to_string()])
        );
        assert_eq!(layer.key(&at("raise_l_i_eyebrow", 0.5)).map(|k| k.value), Some(5.0));
    }

    #[test]
    fn copied_keys_go_through_clipboard_text_and_other_text_is_not_keys() {
        let keys = vec![
            ("open_jaw".to_string(), Key::new(0.0, 10.0)),
            (
                "raise_l_i_eyebrow".to_string(),
                Key { interp: Interp::Bezier, right: Some([0.1, 5.0]), ..Key::new(0.3, -20.0) },
            ),
            ("open_jaw".to_string(), Key::new(0.5, 0.0)),
        ];
        let text = keys_to_text(&keys);
        let mut back = keys_from_text(&text).unwrap();
        back.sort_by(|a, b| a.1.time_secs.total_cmp(&b.1.time_secs));
        assert_eq!(back, keys);
        assert_eq!(keys_from_text("hello"), None);
        assert_eq!(keys_from_text(&text.replace("open_jaw", "open_jaws")), None, "an unknown channel");
        assert_eq!(new_layer_name(&[Layer::new("Layer 1"), Layer::new("hand")]), "Layer 2");
    }

    #[test]
    fn the_channels_a_face_does_not_move_are_named_with_their_layer() {
        let mut hand = Layer::new("hand");
        hand.set_key("raise_l_ear", Key::new(1.0, 50.0));
        hand.set_key("open_jaw", Key::new(1.0, 50.0));
        hand.set_key("gaze_yaw", Key::new(1.0, 50.0));
        let mut moved = vec![true; 68];
        assert!(channels_not_moved(std::slice::from_ref(&hand), &moved).is_empty());
        moved[64] = false; // raise_l_ear
        moved[22] = false; // the left eye's yaw: the right one still turns
        assert_eq!(channels_not_moved(&[hand], &moved), vec!["layer 'hand': raise_l_ear".to_string()]);
    }

    #[test]
    fn channels_are_named_as_the_standard_names_faps() {
        assert_eq!(Channel::parse("open_jaw"), FapId::new(3).map(Channel::Fap));
        assert_eq!(Channel::parse("fap49"), Channel::parse("head_yaw"));
        assert_eq!(Channel::parse("gaze_yaw").map(Channel::faps).map(|f| f.len()), Some(2));
        assert_eq!(Channel::parse("viseme"), None, "the high-level FAPs are not channels");
        assert_eq!(Channel::parse("open_jaws"), None);
        assert_eq!(Channel::parse("fap69"), None);
    }
}
