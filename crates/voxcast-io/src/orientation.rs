//! Anatomical orientation: the three-letter code (LPS, RAS, …) of a direction matrix in a
//! patient space.
//!
//! A code names, for each voxel axis i, j, k in turn, the anatomical direction that the axis
//! points **towards** (nibabel's `aff2axcodes` and ITK 5's `AnatomicalOrientation`
//! "positive" convention; DICOM's patient space is LPS). So the identity direction in an LPS
//! space is `LPS`, and in a RAS space `RAS`. Each axis takes the world axis on which its
//! direction has the largest component, chosen greedily so that no two axes share one; an
//! oblique axis is named by its nearest anatomical direction.

/// A patient space: the anatomical directions its +x, +y, +z point towards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AnatomicalSpace {
    /// +x right, +y anterior, +z superior (NIfTI, NRRD `right-anterior-superior`).
    Ras,
    /// +x left, +y anterior, +z superior (NRRD `left-anterior-superior`).
    Las,
    /// +x left, +y posterior, +z superior (DICOM, ITK, NRRD `left-posterior-superior`).
    Lps,
}

impl AnatomicalSpace {
    /// The letters that +x, +y, +z point towards.
    pub fn letters(self) -> [char; 3] {
        match self {
            AnatomicalSpace::Ras => ['R', 'A', 'S'],
            AnatomicalSpace::Las => ['L', 'A', 'S'],
            AnatomicalSpace::Lps => ['L', 'P', 'S'],
        }
    }

    /// The short name (`RAS`, `LAS`, `LPS`).
    pub fn name(self) -> &'static str {
        match self {
            AnatomicalSpace::Ras => "RAS",
            AnatomicalSpace::Las => "LAS",
            AnatomicalSpace::Lps => "LPS",
        }
    }

    /// The space of an NRRD `space:` value (long or short form, with or without `-time`);
    /// `None` for the non-anatomical spaces (`scanner-xyz`, `3D-right-handed`, …).
    pub fn from_nrrd(value: &str) -> Option<AnatomicalSpace> {
        let v = value.trim().to_ascii_lowercase();
        let v = v.strip_suffix("-time").unwrap_or(&v);
        match v {
            "right-anterior-superior" | "ras" | "rast" => Some(AnatomicalSpace::Ras),
            "left-anterior-superior" | "las" | "last" => Some(AnatomicalSpace::Las),
            "left-posterior-superior" | "lps" | "lpst" => Some(AnatomicalSpace::Lps),
            _ => None,
        }
    }

    /// The NRRD `space:` value of this space.
    pub fn nrrd_name(self) -> &'static str {
        match self {
            AnatomicalSpace::Ras => "right-anterior-superior",
            AnatomicalSpace::Las => "left-anterior-superior",
            AnatomicalSpace::Lps => "left-posterior-superior",
        }
    }
}

impl AnatomicalSpace {
    /// The world unit vector pointing towards anatomical direction `letter` (R, L, A, P, S
    /// or I); `None` for another letter.
    pub fn towards(self, letter: char) -> Option<[f64; 3]> {
        let letters = self.letters();
        let (axis, sign) = match letters.iter().position(|&c| c == letter) {
            Some(axis) => (axis, 1.0),
            None => (letters.iter().position(|&c| c == opposite(letter))?, -1.0),
        };
        let mut v = [0.0; 3];
        v[axis] = sign;
        Some(v)
    }
}

/// A side of the patient that a camera may look from, as 3D Slicer names its 3D views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PatientSide {
    /// In front of the patient, superior up.
    Anterior,
    /// Behind, superior up.
    Posterior,
    /// On the patient's left, superior up.
    Left,
    /// On the patient's right, superior up.
    Right,
    /// Above the head, anterior up.
    Superior,
    /// Below the feet, anterior up.
    Inferior,
}

impl PatientSide {
    /// Every side, in the order of [`PatientSide::NAMES`].
    pub const ALL: [PatientSide; 6] = [
        PatientSide::Anterior,
        PatientSide::Posterior,
        PatientSide::Left,
        PatientSide::Right,
        PatientSide::Superior,
        PatientSide::Inferior,
    ];
    /// The names, as [`PatientSide::name`] writes them.
    pub const NAMES: [&'static str; 6] =
        ["anterior", "posterior", "left", "right", "superior", "inferior"];

    /// The name (`anterior`, …).
    pub fn name(self) -> &'static str {
        Self::NAMES[Self::ALL.iter().position(|&s| s == self).unwrap_or(0)]
    }

    /// The side called `name`.
    pub fn from_name(name: &str) -> Option<PatientSide> {
        Self::NAMES.iter().position(|&n| n == name).map(|i| Self::ALL[i])
    }

    /// The camera looking from this side in `space`: the direction of projection (from
    /// the side towards the centre) and the view-up (superior, or anterior for the views
    /// from above and below), world unit vectors.
    pub fn camera(self, space: AnatomicalSpace) -> ([f64; 3], [f64; 3]) {
        let (from, up) = match self {
            PatientSide::Anterior => ('A', 'S'),
            PatientSide::Posterior => ('P', 'S'),
            PatientSide::Left => ('L', 'S'),
            PatientSide::Right => ('R', 'S'),
            PatientSide::Superior => ('S', 'A'),
            PatientSide::Inferior => ('I', 'A'),
        };
        let toward = |c| space.towards(c).expect("every space names all six directions");
        let position = toward(from);
        (position.map(|v| -v), toward(up))
    }
}

/// The letter opposite an anatomical direction.
fn opposite(c: char) -> char {
    match c {
        'R' => 'L',
        'L' => 'R',
        'A' => 'P',
        'P' => 'A',
        'S' => 'I',
        'I' => 'S',
        other => other,
    }
}

/// The three-letter code of `direction` (row-major; column j is the world direction of
/// voxel axis j) in `space`: letter j is where axis j points towards.
pub fn orientation_code(direction: [[f64; 3]; 3], space: AnatomicalSpace) -> String {
    let letters = space.letters();
    let mut code = ['?'; 3];
    let (mut rows_used, mut cols_used) = ([false; 3], [false; 3]);
    for _ in 0..3 {
        // The largest remaining |component|: world axis `row` of voxel axis `col`.
        let mut best = (0, 0, -1.0f64);
        for (row, r) in direction.iter().enumerate() {
            for (col, v) in r.iter().enumerate() {
                if !rows_used[row] && !cols_used[col] && v.abs() > best.2 {
                    best = (row, col, v.abs());
                }
            }
        }
        let (row, col, _) = best;
        rows_used[row] = true;
        cols_used[col] = true;
        let letter = letters[row];
        code[col] = if direction[row][col] < 0.0 { opposite(letter) } else { letter };
    }
    code.iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    #[test]
    fn sides_look_towards_the_centre_with_superior_up() {
        use AnatomicalSpace::*;
        // RAS: the anterior camera stands at +y and looks along −y, +z up.
        assert_eq!(PatientSide::Anterior.camera(Ras), ([0.0, -1.0, 0.0], [0.0, 0.0, 1.0]));
        // LPS: anterior is −y, so it looks along +y.
        assert_eq!(PatientSide::Anterior.camera(Lps), ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]));
        // The patient's left is +x in LPS and LAS, −x in RAS.
        assert_eq!(PatientSide::Left.camera(Lps).0, [-1.0, 0.0, 0.0]);
        assert_eq!(PatientSide::Left.camera(Ras).0, [1.0, 0.0, 0.0]);
        // From above, anterior up; from below too.
        assert_eq!(PatientSide::Superior.camera(Las), ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0]));
        assert_eq!(PatientSide::Inferior.camera(Lps), ([0.0, 0.0, 1.0], [0.0, -1.0, 0.0]));
        for side in PatientSide::ALL {
            assert_eq!(PatientSide::from_name(side.name()), Some(side));
        }
    }

    #[test]
    fn identity_is_the_space_itself() {
        assert_eq!(orientation_code(IDENTITY, AnatomicalSpace::Lps), "LPS");
        assert_eq!(orientation_code(IDENTITY, AnatomicalSpace::Ras), "RAS");
    }

    #[test]
    fn flips_and_permutations() {
        // brain-mri-nrrd: y flipped in LPS.
        let d = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(orientation_code(d, AnatomicalSpace::Lps), "LAS");
        // dicom-mr-t1-brain (sagittal): columns (0,1,0), (0,0,-1), (-1,0,0) in LPS.
        let d = [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];
        assert_eq!(orientation_code(d, AnatomicalSpace::Lps), "PIR");
        // Slightly oblique axes take their nearest direction.
        let (c, s) = (0.2f64.cos(), 0.2f64.sin());
        let d = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(orientation_code(d, AnatomicalSpace::Ras), "RAS");
        assert_eq!(
            AnatomicalSpace::from_nrrd("left-posterior-superior"),
            Some(AnatomicalSpace::Lps)
        );
        assert_eq!(AnatomicalSpace::from_nrrd("RAS-time"), Some(AnatomicalSpace::Ras));
        assert_eq!(AnatomicalSpace::from_nrrd("3D-left-handed"), None);
    }
}
