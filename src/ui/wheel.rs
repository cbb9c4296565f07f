//! The Plutchik wheel: eight petals in Plutchik's order (joy, trust, fear, surprise, sadness,
//! disgust, anger, anticipation), opposites facing. Click a petal for its basic emotion, drag
//! between two petals to mix them (the dyad sits midway: love between joy and trust), and the
//! distance from the centre is the intensity, up to g at the rim. A pick snaps to the nearest
//! named emotion (Table 1's three bands of each petal, Table 2's dyads of neighbours, neutral at
//! the centre) so that the episode keeps its name; Shift places freely. The mapping is pure and
//! tested; the widget only draws it.

use eframe::egui::{self, Align2, FontId, Sense, Shape, Stroke, Vec2};

use super::theme;
use crate::clip::EmotionSpec;
use crate::emotion::names::all_names;
use crate::emotion::{Family, parse_name};

/// Petals clockwise from the top.
pub const PETALS: [Family; 8] = [
    Family::Joy,
    Family::Trust,
    Family::Fear,
    Family::Surprise,
    Family::Sadness,
    Family::Disgust,
    Family::Anger,
    Family::Anticipation,
];

fn petal_dir(i: usize) -> Vec2 {
    let a = i as f32 * std::f32::consts::TAU / 8.0;
    Vec2::new(a.sin(), -a.cos())
}

fn unit(f: Family) -> [f64; 4] {
    f.unit_vector().map(f64::from)
}

/// The emotion at a point of the wheel: `offset` from the centre in units of the radius (the
/// rim is 1), y down as on screen. Intensity is the distance times `gamma`.
pub fn vector_at(offset: Vec2, gamma: f64) -> [f64; 4] {
    let r = f64::from(offset.length().min(1.0));
    if r < 1e-6 {
        return [0.0; 4];
    }
    // Clockwise angle from the top, in petals.
    let angle = offset.x.atan2(-offset.y).rem_euclid(std::f32::consts::TAU);
    let pos = f64::from(angle / (std::f32::consts::TAU / 8.0));
    let i = pos.floor() as usize % 8;
    let f = pos - pos.floor();
    let (wa, wb) = ((2.0 * (1.0 - f)).min(1.0), (2.0 * f).min(1.0));
    let (a, b) = (unit(PETALS[i]), unit(PETALS[(i + 1) % 8]));
    let k = r * gamma;
    std::array::from_fn(|j| k * (wa * a[j] + wb * b[j]))
}

/// Where a vector shows on the wheel: the sum of its families' petal directions weighted by
/// their values (exact for one family or two neighbours).
pub fn position_of(axes: [f64; 4], gamma: f64) -> Vec2 {
    let mut p = Vec2::ZERO;
    let mut strongest = 0f64;
    for (i, family) in PETALS.iter().enumerate() {
        let u = unit(*family);
        let v: f64 = (0..4).map(|j| axes[j] * u[j]).sum::<f64>().max(0.0);
        strongest = strongest.max(v);
        p += petal_dir(i) * v as f32;
    }
    if p.length() < 1e-6 {
        return Vec2::ZERO;
    }
    p.normalized() * (strongest / gamma).min(1.0) as f32
}

/// Where the wheel marks a vector: one dot for its strongest family, drawn toward its
/// strongest neighbour petal when that is present too (as [`position_of`], exact there), and a
/// dot of its own for every other family present. The sum of petal directions of families that
/// are not neighbours points at a petal that has nothing to do with them (anger + trust would
/// sit on joy), so those are never summed. The first mark is the main one.
pub fn marks_of(axes: [f64; 4], gamma: f64) -> Vec<Vec2> {
    let strength = |i: usize| -> f64 {
        let u = unit(PETALS[i]);
        (0..4).map(|j| axes[j] * u[j]).sum::<f64>()
    };
    let mut present: Vec<(usize, f64)> = (0..8)
        .map(|i| (i, strength(i)))
        .filter(|(_, v)| *v >= f64::from(crate::emotion::names::ABSENT_BELOW))
        .collect();
    // Strongest first; ties keep petal order.
    present.sort_by(|a, b| b.1.total_cmp(&a.1));
    let Some(&(main, _)) = present.first() else { return vec![position_of(axes, gamma)] };
    let neighbour = present.iter().skip(1).find(|(i, _)| (i + 1) % 8 == main || (main + 1) % 8 == *i).map(|p| p.0);
    let on_petals = |petals: &[usize]| -> [f64; 4] {
        let mut v = [0.0; 4];
        for &i in petals {
            let u = unit(PETALS[i]);
            for j in 0..4 {
                v[j] += u[j] * strength(i);
            }
        }
        v
    };
    let main_petals: Vec<usize> = std::iter::once(main).chain(neighbour).collect();
    let mut marks = vec![position_of(on_petals(&main_petals), gamma)];
    for (i, v) in &present {
        if !main_petals.contains(i) {
            marks.push(petal_dir(*i) * (v / gamma).min(1.0) as f32);
        }
    }
    marks
}

/// The names a pick snaps to, with their places on the wheel: those the wheel shows where it
/// makes them (a dyad of two petals apart would sit on the petal between and is left out).
fn snap_targets(gamma: f64) -> Vec<(String, Vec2)> {
    all_names()
        .into_iter()
        .filter_map(|name| {
            let axes = parse_name(&name).ok()?.axes().map(f64::from);
            let at = position_of(axes, gamma);
            let back = vector_at(at, gamma);
            (0..4).all(|j| (back[j] - axes[j]).abs() < 1e-4).then_some((name, at))
        })
        .collect()
}

/// What a pick at `offset` (as for [`vector_at`]) gives: the nearest named emotion, or with
/// `free` the exact vector there.
pub fn pick_at(offset: Vec2, gamma: f64, free: bool) -> EmotionSpec {
    let exact = || EmotionSpec::Vector(vector_at(offset, gamma));
    if free {
        return exact();
    }
    let offset = if offset.length() > 1.0 { offset.normalized() } else { offset };
    snap_targets(gamma)
        .into_iter()
        .min_by(|a, b| (a.1 - offset).length().total_cmp(&(b.1 - offset).length()))
        .map_or_else(exact, |(name, _)| EmotionSpec::Named(name))
}

/// Draws the wheel; returns the new emotion while the user clicks or drags on it.
pub fn wheel_ui(ui: &mut egui::Ui, axes: [f64; 4], gamma: f64, diameter: f32) -> egui::Response {
    let (rect, mut response) = ui.allocate_exact_size(Vec2::splat(diameter), Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    let c = rect.center();
    let radius = diameter * 0.5 - 2.0;
    for (i, family) in PETALS.iter().enumerate() {
        let colour = theme::emotion_colour(unit(*family));
        let d = petal_dir(i);
        let side = Vec2::new(-d.y, d.x);
        let petal = vec![
            c + d * radius * 0.12,
            c + (d * 0.55 + side * 0.2) * radius,
            c + d * radius,
            c + (d * 0.55 - side * 0.2) * radius,
        ];
        painter.add(Shape::convex_polygon(petal, colour.gamma_multiply(0.8), Stroke::NONE));
        painter.text(
            c + d * radius * 0.62,
            Align2::CENTER_CENTER,
            family.name(),
            FontId::proportional(9.0),
            theme::ON_FILL,
        );
    }
    // Band rings: the basic intensity and the attenuated / extrapolated thresholds.
    for (k, w) in [(0.7, 0.5), (1.0, 1.0), (1.3, 0.5)] {
        painter.circle_stroke(c, radius * (k / gamma) as f32, Stroke::new(w, ui.visuals().weak_text_color()));
    }
    let marks = marks_of(axes, gamma);
    // The other families present as hollow rings, the main dot over them.
    for m in marks.iter().skip(1) {
        painter.circle_stroke(c + *m * radius, 4.0, Stroke::new(2.0, theme::SELECTION));
    }
    painter.circle(c + marks[0] * radius, 5.0, theme::SELECTION, Stroke::new(1.5, theme::ON_FILL));
    if let Some(p) = response.interact_pointer_pos().filter(|_| response.dragged() || response.clicked()) {
        let free = ui.input(|i| i.modifiers.shift);
        let spec = pick_at((p - c) / radius, gamma, free);
        ui.data_mut(|d| d.insert_temp(response.id, spec));
        response.mark_changed();
    }
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Slider, true, "Plutchik wheel"));
    response.on_hover_text("Click or drag: the nearest named emotion. Shift: place freely.")
}

/// The emotion picked by the last interaction with the wheel whose response is given.
pub fn picked(ui: &egui::Ui, response: &egui::Response) -> Option<EmotionSpec> {
    response.changed().then(|| ui.data(|d| d.get_temp::<EmotionSpec>(response.id))).flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn petals_give_their_basic_emotion_and_midway_gives_the_dyad() {
        // Top petal at the basic ring (r = 1/g).
        let joy = vector_at(Vec2::new(0.0, -0.5), 2.0);
        assert!((joy[0] - 1.0).abs() < 1e-6 && joy[1..].iter().all(|a| a.abs() < 1e-6), "{joy:?}");
        // Between joy (top) and trust (top right): love = joy + trust.
        let a = std::f32::consts::TAU / 16.0;
        let love = vector_at(Vec2::new(a.sin(), -a.cos()) * 0.5, 2.0);
        assert!((love[0] - 1.0).abs() < 1e-5 && (love[2] - 1.0).abs() < 1e-5, "{love:?}");
        let name = crate::emotion::name_of(crate::emotion::EmotionVector(love.map(|x| x as f32))).primary_text();
        assert_eq!(name, "love");
        // Bottom: sadness; the rim is intensity g.
        let grief = vector_at(Vec2::new(0.0, 1.0), 2.0);
        assert!((grief[0] + 2.0).abs() < 1e-6, "{grief:?}");
        assert_eq!(vector_at(Vec2::ZERO, 2.0), [0.0; 4]);
    }

    #[test]
    fn a_pick_snaps_to_the_nearest_name_and_shift_places_freely() {
        let near_trust = Vec2::new(0.6, -0.62) * 0.52;
        assert_eq!(pick_at(near_trust, 2.0, false), EmotionSpec::Named("trust".into()));
        assert!(matches!(pick_at(near_trust, 2.0, true), EmotionSpec::Vector(v) if v[2] > 0.8 && v[0] > 0.0));
        // Midway between joy and trust, further out: intense love.
        let a = std::f32::consts::TAU / 16.0;
        assert_eq!(pick_at(Vec2::new(a.sin(), -a.cos()) * 0.72, 2.0, false), EmotionSpec::Named("intense love".into()));
        assert_eq!(pick_at(Vec2::new(0.0, 0.02), 2.0, false), EmotionSpec::Named("neutral".into()));
        assert_eq!(pick_at(Vec2::new(0.0, 0.3), 2.0, false), EmotionSpec::Named("pensiveness".into()));
        // Every snapped name shows where it snaps: no two names share a place.
        let targets = snap_targets(2.0);
        for (i, (a, pa)) in targets.iter().enumerate() {
            for (b, pb) in &targets[i + 1..] {
                assert!((*pa - *pb).length() > 0.05, "{a} and {b} at one place");
            }
        }
        assert!(targets.len() >= 1 + 24 + 24, "{}", targets.len());
    }

    #[test]
    fn families_that_are_not_neighbours_each_get_their_own_mark_never_an_unrelated_petal() {
        let at_petal = |m: Vec2| {
            let angle = m.x.atan2(-m.y).rem_euclid(std::f32::consts::TAU);
            PETALS[(angle / (std::f32::consts::TAU / 8.0)).round() as usize % 8]
        };
        // Anger + trust: three petals apart; their summed directions point at joy.
        let anger_trust = [0.0, 1.0, 1.0, 0.0];
        assert_eq!(at_petal(position_of(anger_trust, 2.0)), Family::Joy, "the sum the wheel used to show");
        let marks = marks_of(anger_trust, 2.0);
        let petals: Vec<Family> = marks.iter().map(|m| at_petal(*m)).collect();
        assert_eq!(petals.len(), 2, "{marks:?}");
        assert!(petals.contains(&Family::Anger) && petals.contains(&Family::Trust), "{petals:?}");
        assert!(marks.iter().all(|m| (m.length() - 0.5).abs() < 1e-4), "intensity 1 of 2: half-way out");
        // The stronger family is the main dot.
        assert_eq!(at_petal(marks_of([0.0, 1.5, 0.8, 0.0], 2.0)[0]), Family::Anger);
        // Neighbours stay one dot between them, as picked (love between joy and trust).
        let love = marks_of([1.0, 0.0, 1.0, 0.0], 2.0);
        assert_eq!(love.len(), 1);
        assert!((love[0] - position_of([1.0, 0.0, 1.0, 0.0], 2.0)).length() < 1e-6);
        assert_eq!(marks_of([0.0; 4], 2.0), vec![Vec2::ZERO]);
    }

    #[test]
    fn a_vector_shows_where_it_was_picked() {
        for offset in [Vec2::new(0.0, -0.5), Vec2::new(0.7, 0.0), Vec2::new(-0.3, 0.3)] {
            let v = vector_at(offset, 2.0);
            let back = position_of(v, 2.0);
            assert!((back - offset).length() < 0.05, "{offset:?} -> {v:?} -> {back:?}");
        }
    }
}
