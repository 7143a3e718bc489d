//! Simulation parameters, with Origami Simulator's defaults and slider ranges.

/// The solver's parameters. Every stiffness is for the model normalised to radius 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Axial stiffness EA of the bars: `k_axial = EA / l0`. Default 20 (range 10–100).
    pub axial_stiffness: f32,
    /// Face (interior angle) stiffness `k_face`, not length-scaled. Default 0.2 (0–5).
    pub face_stiffness: f32,
    /// Mountain/valley crease stiffness: `k_crease = l0 · k_fold`. Default 0.7 (0–3).
    pub fold_stiffness: f32,
    /// Facet crease stiffness (target 0): `k_crease = l0 · k_facet`. Default 0.7 (0–3).
    pub facet_stiffness: f32,
    /// Damping ratio ζ: `c = 2 ζ sqrt(k_axial m)` per bar. Default 0.45 (0.01–0.5).
    pub damping: f32,
    /// Fold percent, −100 … 100: multiplies every target angle (−100 swaps mountain and
    /// valley). Default 100 (the Origami Simulator app starts at 60).
    pub fold_percent: f32,
}

impl Params {
    /// Origami Simulator's defaults, fully folded.
    pub const DEFAULT: Params = Params {
        axial_stiffness: 20.0,
        face_stiffness: 0.2,
        fold_stiffness: 0.7,
        facet_stiffness: 0.7,
        damping: 0.45,
        fold_percent: 100.0,
    };

    /// Origami Simulator's slider ranges `(min, max)`, in field order. Values outside them
    /// are allowed (stiff materials need EA ≫ 100) but may need smaller steps.
    pub const RANGES: [(&'static str, f32, f32); 6] = [
        ("axial_stiffness", 10.0, 100.0),
        ("face_stiffness", 0.0, 5.0),
        ("fold_stiffness", 0.0, 3.0),
        ("facet_stiffness", 0.0, 3.0),
        ("damping", 0.01, 0.5),
        ("fold_percent", -100.0, 100.0),
    ];

    /// Sets the fold percent.
    pub fn with_fold_percent(mut self, p: f32) -> Self {
        self.fold_percent = p;
        self
    }

    /// Sets the axial stiffness EA.
    pub fn with_axial_stiffness(mut self, x: f32) -> Self {
        self.axial_stiffness = x;
        self
    }

    /// Sets the face stiffness.
    pub fn with_face_stiffness(mut self, x: f32) -> Self {
        self.face_stiffness = x;
        self
    }

    /// Sets the fold stiffness.
    pub fn with_fold_stiffness(mut self, x: f32) -> Self {
        self.fold_stiffness = x;
        self
    }

    /// Sets the facet stiffness.
    pub fn with_facet_stiffness(mut self, x: f32) -> Self {
        self.facet_stiffness = x;
        self
    }

    /// Sets the damping ratio.
    pub fn with_damping(mut self, x: f32) -> Self {
        self.damping = x;
        self
    }

    /// Checks that every value is finite and physically meaningful (stiffnesses ≥ 0, EA > 0,
    /// damping ≥ 0). Returns the name of the first bad field.
    pub fn validate(&self) -> Result<(), String> {
        let fields = [
            ("axial_stiffness", self.axial_stiffness, true),
            ("face_stiffness", self.face_stiffness, false),
            ("fold_stiffness", self.fold_stiffness, false),
            ("facet_stiffness", self.facet_stiffness, false),
            ("damping", self.damping, false),
        ];
        for (name, v, strictly) in fields {
            if !v.is_finite() || v < 0.0 || (strictly && v == 0.0) {
                return Err(format!(
                    "{name} = {v} is invalid: it must be a finite number {} 0",
                    if strictly { ">" } else { ">=" }
                ));
            }
        }
        if !self.fold_percent.is_finite() {
            return Err(format!(
                "fold_percent = {} is not finite",
                self.fold_percent
            ));
        }
        Ok(())
    }
}

impl Default for Params {
    fn default() -> Self {
        Self::DEFAULT
    }
}
