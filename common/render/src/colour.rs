//! Colours: linear RGB for shading, the sRGB encoding of the output, and the segmentation palette of
//! SPEC B.9.3.

/// A linear-light RGB colour, each channel in 0..=1 (a shader colour, not an sRGB pixel value).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgb(pub [f64; 3]);

/// The body's Lambert colour in the 2021 simple scene (SPEC B.7.8): a neutral blue-grey.
pub const BODY_COLOUR: Rgb = Rgb([0.5, 0.5, 0.7]);
/// The default cloth colour of the 2021 simple scene (SPEC B.7.8).
pub const GARMENT_COLOUR: Rgb = Rgb([0.8, 0.2, 0.2]);

/// The segmentation palette of the 2021 garment viewer (SPEC B.9.3), sRGB hex.
const PALETTE: [u32; 6] = [0xFF0900, 0xFF7F00, 0xFFEF00, 0x00F11D, 0x0079FF, 0xA800FF];

impl Rgb {
    pub const WHITE: Rgb = Rgb([1.0; 3]);
    pub const BLACK: Rgb = Rgb([0.0; 3]);

    /// Every channel finite and within 0..=1.
    pub fn validate(&self) -> Result<(), String> {
        if self.0.iter().all(|c| (0.0..=1.0).contains(c)) {
            Ok(())
        } else {
            Err(format!("colour {:?} is not within 0..=1", self.0))
        }
    }

    /// The linear colour of an sRGB pixel value `0xRRGGBB`.
    pub fn from_srgb_hex(hex: u32) -> Rgb {
        let c = |shift: u32| srgb8_to_linear(((hex >> shift) & 0xFF) as u8);
        Rgb([c(16), c(8), c(0)])
    }
}

/// sRGB transfer function (IEC 61966-2-1), linear 0..=1 to an 8-bit value, rounded to nearest: the byte
/// whose interval `[(v - 0.5) / 255, (v + 0.5) / 255)` holds the encoded value. Found by binary search over
/// the 255 interval bounds decoded once to linear light (no `powf` per pixel: it was a tenth of a render).
pub fn linear_to_srgb8(x: f64) -> u8 {
    static BOUNDS: std::sync::OnceLock<[f64; 255]> = std::sync::OnceLock::new();
    let bounds = BOUNDS.get_or_init(|| std::array::from_fn(|k| srgb_unit_to_linear((k as f64 + 0.5) / 255.0)));
    // NaN goes to 0 (it compares false), like the clamp of an out-of-range value.
    bounds.partition_point(|&b| b <= x) as u8
}

/// The inverse of [`linear_to_srgb8`].
pub fn srgb8_to_linear(v: u8) -> f64 {
    srgb_unit_to_linear(f64::from(v) / 255.0)
}

/// Colours of segmentation labels as the 2021 viewer draws them (SPEC B.9.3): the label's index in the
/// panel order gives `palette[i mod 6] / (i div 6 + 1)`; `stitch` is black; any other label (`None`,
/// `Other`, a panel not in the order) is white.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentationPalette {
    panel_order: Vec<String>,
}

impl SegmentationPalette {
    /// The palette for panels in this order (a spec's `panel_order`).
    pub fn new(panel_order: Vec<String>) -> Self {
        Self { panel_order }
    }

    /// The panel order from labels in the order they first appear, skipping `stitch` and `None`. Our
    /// meshes number vertices panel by panel in `panel_order`, so for them this is the spec's order.
    pub fn from_first_appearance<'a>(labels: impl IntoIterator<Item = &'a str>) -> Self {
        let mut order: Vec<String> = Vec::new();
        for l in labels {
            if l != "stitch" && l != "None" && !order.iter().any(|o| o == l) {
                order.push(l.to_owned());
            }
        }
        Self::new(order)
    }

    pub fn panel_order(&self) -> &[String] {
        &self.panel_order
    }

    /// The linear colour of `label`.
    pub fn colour(&self, label: &str) -> Rgb {
        if label == "stitch" {
            return Rgb::BLACK;
        }
        match self.panel_order.iter().position(|p| p == label) {
            Some(i) => {
                // The viewer divides the (sRGB) palette value; do the same, then linearise.
                let hex = PALETTE[i % PALETTE.len()];
                let div = (i / PALETTE.len() + 1) as f64;
                let c = |shift: u32| srgb_unit_to_linear(f64::from((hex >> shift) & 0xFF) / 255.0 / div);
                Rgb([c(16), c(8), c(0)])
            }
            None => Rgb::WHITE,
        }
    }
}

/// sRGB decoding of a value in 0..=1.
fn srgb_unit_to_linear(s: f64) -> f64 {
    if s <= 0.040_45 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_byte() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb8(srgb8_to_linear(v)), v);
        }
        assert_eq!(linear_to_srgb8(-1.0), 0);
        assert_eq!(linear_to_srgb8(2.0), 255);
    }

    #[test]
    fn palette_follows_the_2021_viewer() {
        let p = SegmentationPalette::from_first_appearance([
            "front", "stitch", "back", "front", "None", "a", "b", "c", "d", "e",
        ]);
        assert_eq!(p.panel_order(), ["front", "back", "a", "b", "c", "d", "e"]);
        let srgb = |c: Rgb| c.0.map(linear_to_srgb8);
        assert_eq!(srgb(p.colour("front")), [0xFF, 0x09, 0x00]);
        assert_eq!(srgb(p.colour("back")), [0xFF, 0x7F, 0x00]);
        assert_eq!(srgb(p.colour("d")), [0xA8, 0x00, 0xFF]);
        // The seventh panel starts the palette again at half the value.
        let e = srgb(p.colour("e"));
        assert!(e[0].abs_diff(0x80) <= 1 && e[1].abs_diff(0x05) <= 1 && e[2] == 0, "{e:?}");
        assert_eq!(p.colour("stitch"), Rgb::BLACK);
        assert_eq!(p.colour("None"), Rgb::WHITE);
        assert_eq!(p.colour("sleeve"), Rgb::WHITE);
    }
}
