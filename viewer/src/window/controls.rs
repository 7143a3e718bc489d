//! The window's controls: what they edit ([`Controls`]), the panels that draw them, and the
//! [`Action`]s a frame's clicks ask for (carried out by the window after the UI pass).

use bar_hinge::contact::ContactOptions;
use bar_hinge::Params;
use std::path::PathBuf;

/// The kinds of edge the window can show or hide, in the order of [`Controls::show_edges`].
pub const EDGE_KINDS: [&str; 4] = ["mountain", "valley", "facet", "border"];

/// What the controls edit.
pub struct Controls {
    pub params: Params,
    pub steps_per_frame: u32,
    pub playing: bool,
    pub strain: bool,
    pub strain_clip: f32,
    pub show_edges: [bool; 4],
    pub open_path: String,
    pub status: String,
    /// Fold with the implicit solver (Newton on the energy, CPU) instead of the dynamics.
    pub implicit: bool,
    /// Self-contact on (in whichever solver folds).
    pub contact: bool,
    /// The sheet thickness with contact, in per cent of the pattern's radius (model units
    /// × 100); default 0.25, [`bar_hinge::contact::ContactOptions::DEFAULT_THICKNESS`].
    pub thickness_percent: f64,
    /// The pattern's number of fold stages, when it has any (the timeline slider).
    pub stage_count: Option<usize>,
    /// Where the timeline is: 0 flat … `stage_count` all stages folded.
    pub stage_position: f32,
    /// Frames recorded so far, while recording.
    pub recorded: Option<usize>,
    /// The desktop window (a path box; "Open…" is the desktop's dialog) or the web page
    /// (no path box; "Open…" is the browser's file picker).
    pub web: bool,
    /// Patterns offered in the examples menu (the web page's bundled ones), by name.
    pub examples: Vec<String>,
    /// A plain drag (one finger on a touch screen) pulls the vertex under it, as ctrl-drag
    /// does; where no vertex is near, it orbits. Offered in the web page. Default off.
    pub pull: bool,
}

impl Controls {
    /// The controls a window starts with.
    pub fn new(params: Params) -> Controls {
        Controls {
            params,
            steps_per_frame: 100,
            playing: true,
            strain: false,
            strain_clip: 5.0,
            show_edges: [true, true, false, true],
            open_path: String::new(),
            status: String::new(),
            implicit: false,
            contact: false,
            thickness_percent: 100.0 * ContactOptions::DEFAULT_THICKNESS,
            stage_count: None,
            stage_position: 0.0,
            recorded: None,
            web: false,
            examples: Vec::new(),
            pull: false,
        }
    }

    /// The contact the controls ask for, in model units: `None` when off (or at thickness 0).
    pub fn contact_options(&self) -> Option<ContactOptions> {
        (self.contact && self.thickness_percent > 0.0)
            .then(|| ContactOptions::DEFAULT.with_thickness(self.thickness_percent / 100.0))
    }
}

/// The thickness slider's range, per cent of the radius (a start value outside it widens it).
pub const THICKNESS_PERCENT: std::ops::RangeInclusive<f64> = 0.05..=2.0;

/// What a click asks for.
pub enum Action {
    /// The desktop's file dialog (through the XDG portal), or the browser's file picker.
    Dialog,
    /// Load example `k` of [`Controls::examples`].
    Example(usize),
    Step,
    /// The explicit run settled where it is: Newton's method to the static equilibrium
    /// nearest the current state, with the controls' contact ([`crate::app::settle_explicit`]);
    /// the dynamics then pause.
    Settle,
    Reset,
    Params,
    Open(PathBuf),
    Export(&'static str),
    /// The timeline moved: new stage targets.
    Stage,
    /// Start recording, to be saved in this format (`gif` or `glb`; in the page also
    /// `fold`).
    Record(&'static str),
    /// Stop recording and save.
    StopRecording,
}

/// The Settle button, for the window and the page alike: pauses the dynamics, settles
/// `solver` (the pattern `name`) with the contact `c` asks for
/// ([`crate::app::settle_explicit`]) and puts what happened in the status line.
pub fn settle(c: &mut Controls, solver: &mut dyn bar_hinge::Solver, name: &str) {
    c.playing = false;
    let r = crate::app::settle_explicit(solver, c.contact_options());
    c.status = settle_line(r, name);
}

/// The status line after the Settle button: what [`crate::app::settle_explicit`] did to the
/// pattern `name`.
pub fn settle_line(
    r: Result<crate::app::SettleReport, bar_hinge::SolverError>,
    name: &str,
) -> String {
    match r {
        Ok(s) if s.converged => format!(
            "settled in {} Newton iterations ({:.2} s): at rest, fold-angle error {:.2}° before; Play resumes the dynamics",
            s.iterations, s.seconds, s.rms_before
        ),
        Ok(s) => format!(
            "settling did not converge in {} Newton iterations (relative residual {:.1e}): the state is kept",
            s.iterations, s.residual
        ),
        Err(e) => crate::app::solver_error(name, e).message,
    }
}

/// Draws the side and status panels into `ui`, editing `c`; returns the actions asked for.
/// The sliders are [`Params::RANGES`]'s, fold percent first as in Origami Simulator.
pub fn panels(ui: &mut egui::Ui, c: &mut Controls, status_line: String) -> Vec<Action> {
    let mut actions = Vec::new();
    egui::Panel::left("controls").show(ui, |ui| {
        ui.heading("origami");
        ui.horizontal(|ui| {
            if ui
                .button(if c.playing { "Pause" } else { "Play" })
                .clicked()
            {
                c.playing = !c.playing;
            }
            if ui.button("Step").clicked() {
                actions.push(Action::Step);
            }
            // The implicit method is at a static equilibrium already when it stops.
            if ui
                .add_enabled(!c.implicit, egui::Button::new("Settle"))
                .on_hover_text(
                    "Newton's method from here to the static equilibrium nearest this state (contact included when on): the fold at rest; Play resumes the dynamics",
                )
                .clicked()
            {
                actions.push(Action::Settle);
            }
            if ui.button("Reset").clicked() {
                actions.push(Action::Reset);
            }
        });
        ui.horizontal(|ui| {
            let before = c.implicit;
            ui.radio_value(&mut c.implicit, false, "explicit");
            ui.radio_value(&mut c.implicit, true, "implicit (Newton)");
            if c.implicit != before {
                actions.push(Action::Reset);
            }
        });
        // Contact starts from the flat sheet: layers that already pass through each other
        // cannot be untangled by a barrier, so a change folds again from the start.
        ui.horizontal(|ui| {
            if ui.checkbox(&mut c.contact, "contact").changed() {
                actions.push(Action::Reset);
            }
            let range = THICKNESS_PERCENT.start().min(c.thickness_percent)
                ..=THICKNESS_PERCENT.end().max(c.thickness_percent);
            let r = ui.add_enabled(
                c.contact,
                egui::Slider::new(&mut c.thickness_percent, range)
                    .logarithmic(true)
                    .text("thickness % of radius"),
            );
            if c.contact && (r.drag_stopped() || (r.changed() && !r.dragged())) {
                actions.push(Action::Reset);
            }
        });
        let before = c.params;
        // Origami Simulator's sliders: fold percent first, then the material.
        let mut sliders: Vec<_> = Params::RANGES.iter().zip(c.params.values_mut()).collect();
        sliders.rotate_right(1);
        for (k, (r, v)) in sliders.into_iter().enumerate() {
            ui.add(egui::Slider::new(v, r.min..=r.max).text(r.label));
            if k == 0 {
                ui.separator();
            }
        }
        ui.add(
            egui::Slider::new(&mut c.steps_per_frame, 1..=2000)
                .logarithmic(true)
                .text("steps/frame"),
        );
        if c.params != before {
            actions.push(Action::Params);
        }
        if let Some(k) = c.stage_count {
            let before = c.stage_position;
            ui.add(egui::Slider::new(&mut c.stage_position, 0.0..=k as f32).text("stage"));
            if c.stage_position != before {
                actions.push(Action::Stage);
            }
        }
        ui.separator();
        ui.horizontal(|ui| {
            ui.radio_value(&mut c.strain, false, "material");
            ui.radio_value(&mut c.strain, true, "strain");
        });
        if c.strain {
            ui.add(egui::Slider::new(&mut c.strain_clip, 0.1..=20.0).text("clip %"));
        }
        ui.label("edges");
        ui.horizontal_wrapped(|ui| {
            for (k, name) in EDGE_KINDS.iter().enumerate() {
                ui.checkbox(&mut c.show_edges[k], *name);
            }
        });
        ui.separator();
        if !c.web {
            ui.horizontal(|ui| {
                ui.text_edit_singleline(&mut c.open_path);
                if ui.button("Open").clicked() && !c.open_path.trim().is_empty() {
                    actions.push(Action::Open(PathBuf::from(c.open_path.trim())));
                }
            });
        }
        ui.horizontal(|ui| {
            if ui.button("Open…").clicked() {
                actions.push(Action::Dialog);
            }
            if !c.examples.is_empty() {
                egui::ComboBox::from_id_salt("examples")
                    .selected_text("Examples")
                    .show_ui(ui, |ui| {
                        for (k, name) in c.examples.iter().enumerate() {
                            if ui.selectable_label(false, name).clicked() {
                                actions.push(Action::Example(k));
                            }
                        }
                    });
            }
        });
        ui.label(if c.web {
            "or drop a .fold / .svg file on the page"
        } else {
            "or drop a .fold / .svg file on the window"
        });
        ui.horizontal(|ui| {
            for ext in ["fold", "obj", "stl", "png"] {
                if ui
                    .button(format!("Export {}", ext.to_uppercase()))
                    .clicked()
                {
                    actions.push(Action::Export(ext));
                }
            }
        });
        // The window records GIF and glTF; the page also multi-frame FOLD.
        {
            let kinds: &[(&'static str, &str)] = if c.web {
                &[
                    ("gif", "Record GIF"),
                    ("glb", "Record glTF"),
                    ("fold", "Record FOLD frames"),
                ]
            } else {
                &[("gif", "Record GIF"), ("glb", "Record glTF")]
            };
            ui.horizontal(|ui| match c.recorded {
            None => {
                for &(ext, label) in kinds {
                    if ui.button(label).clicked() {
                        actions.push(Action::Record(ext));
                    }
                }
            }
            Some(n) => {
                if ui.button(format!("Stop and save ({n} frames)")).clicked() {
                    actions.push(Action::StopRecording);
                }
            }
            });
        }
        ui.separator();
        if c.web {
            ui.checkbox(&mut c.pull, "drag pulls a vertex (touch)");
        }
        ui.label(if c.web {
            "drag: orbit · right-drag or shift-drag: pan · wheel or pinch: zoom · ctrl-drag, or drag with \"drag pulls a vertex\" on: pull a vertex"
        } else {
            "drag: orbit · right-drag: pan · wheel: zoom · ctrl-drag: pull a vertex"
        });
        if !c.status.is_empty() {
            ui.colored_label(egui::Color32::from_rgb(160, 40, 40), &c.status);
        }
    });
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.label(status_line);
    });
    actions
}

/// egui's usual fonts (Ubuntu Light for text, Hack for code), taken from the font crate
/// directly: the registry lacks the 0.38 release of egui's default-fonts feature.
pub fn fonts() -> egui::FontDefinitions {
    let mut f = egui::FontDefinitions::empty();
    f.font_data.insert(
        "ubuntu".into(),
        std::sync::Arc::new(egui::FontData::from_static(
            epaint_default_fonts::UBUNTU_LIGHT,
        )),
    );
    f.font_data.insert(
        "hack".into(),
        std::sync::Arc::new(egui::FontData::from_static(
            epaint_default_fonts::HACK_REGULAR,
        )),
    );
    f.families.insert(
        egui::FontFamily::Proportional,
        vec!["ubuntu".into(), "hack".into()],
    );
    f.families.insert(
        egui::FontFamily::Monospace,
        vec!["hack".into(), "ubuntu".into()],
    );
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_options_follow_the_box_and_the_slider() {
        let mut c = Controls::new(Params::DEFAULT);
        assert_eq!(c.contact_options(), None, "off by default");
        c.contact = true;
        // The default slider position is the library's default thickness (to rounding).
        let d = c.contact_options().unwrap();
        assert!((d.thickness - ContactOptions::DEFAULT_THICKNESS).abs() < 1e-15);
        assert_eq!(d.stiffness, ContactOptions::DEFAULT.stiffness);
        // Per cent of the radius to model units (radius 1).
        c.thickness_percent = 1.5;
        let h = c.contact_options().unwrap().thickness;
        assert!((h - 0.015).abs() < 1e-9, "{h}");
        c.thickness_percent = 0.0;
        assert_eq!(c.contact_options(), None, "thickness 0 is off");
    }
}
