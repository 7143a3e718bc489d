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

    /// Origami Simulator's slider ranges, in field order (the order of [`Self::values_mut`]).
    /// Values outside them are allowed (stiff materials need EA ≫ 100) but may need smaller
    /// steps.
    pub const RANGES: [ParamRange; 6] = [
        ParamRange::new("axial_stiffness", "axial EA", 10.0, 100.0),
        ParamRange::new("face_stiffness", "face", 0.0, 5.0),
        ParamRange::new("fold_stiffness", "fold", 0.0, 3.0),
        ParamRange::new("facet_stiffness", "facet", 0.0, 3.0),
        ParamRange::new("damping", "damping ζ", 0.01, 0.5),
        ParamRange::new("fold_percent", "fold %", -100.0, 100.0),
    ];

    /// Every field, in the order of [`Self::RANGES`] (for sliders and scripts).
    pub fn values_mut(&mut self) -> [&mut f32; 6] {
        [
            &mut self.axial_stiffness,
            &mut self.face_stiffness,
            &mut self.fold_stiffness,
            &mut self.facet_stiffness,
            &mut self.damping,
            &mut self.fold_percent,
        ]
    }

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
    /// damping ≥ 0, a finite fold percent); the error names the first bad field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let fields = [
            ("axial_stiffness", self.axial_stiffness, Rule::Positive),
            ("face_stiffness", self.face_stiffness, Rule::NonNegative),
            ("fold_stiffness", self.fold_stiffness, Rule::NonNegative),
            ("facet_stiffness", self.facet_stiffness, Rule::NonNegative),
            ("damping", self.damping, Rule::NonNegative),
            ("fold_percent", self.fold_percent, Rule::Finite),
        ];
        for (field, value, rule) in fields {
            let ok = value.is_finite()
                && match rule {
                    Rule::Positive => value > 0.0,
                    Rule::NonNegative => value >= 0.0,
                    Rule::Finite => true,
                };
            if !ok {
                return Err(ParamError { field, value, rule });
            }
        }
        Ok(())
    }
}

/// One parameter's slider range (Origami Simulator's): [`Params::RANGES`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRange {
    /// The field's name, as in [`Params`] (and, with `-` for `_`, the CLI's option).
    pub name: &'static str,
    /// A short label for a slider.
    pub label: &'static str,
    /// The slider's minimum.
    pub min: f32,
    /// The slider's maximum.
    pub max: f32,
}

impl ParamRange {
    const fn new(name: &'static str, label: &'static str, min: f32, max: f32) -> Self {
        ParamRange {
            name,
            label,
            min,
            max,
        }
    }
}

/// What a parameter must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// A finite number > 0.
    Positive,
    /// A finite number ≥ 0.
    NonNegative,
    /// A finite number.
    Finite,
}

/// A parameter out of its domain ([`Params::validate`]): fix the named field.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value} is invalid: it must be {}", match rule {
    Rule::Positive => "a finite number > 0",
    Rule::NonNegative => "a finite number >= 0",
    Rule::Finite => "a finite number",
})]
pub struct ParamError {
    /// The field, as named in [`Params`].
    pub field: &'static str,
    /// The value given.
    pub value: f32,
    /// What it must be.
    pub rule: Rule,
}

impl Default for Params {
    fn default() -> Self {
        Self::DEFAULT
    }
}
