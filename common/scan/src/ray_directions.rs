//! Seeded scan-ray directions: one counter-based generator per face, so a face's rays depend only on the
//! sample seed and the face index (never on which thread runs it, or on the faces before it).
//!
//! The key is the sample seed mixed with a domain tag (so the scan's stream differs from the other uses of
//! the same seed, e.g. the sample name); the ChaCha8 stream number is the face index. Directions are uniform
//! on the unit sphere, like the original's normalised Gaussian 3-vectors (SPEC B.10), drawn by rejection from
//! the cube: only +, *, comparisons and a correctly rounded square root, so they are the same bits on every
//! platform (no libm `sin`/`cos`/`ln`).

use gf_geom::math::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Mixed into the seed so the scan's generator never coincides with another stage's generator of the same
/// sample seed (the ASCII of "gf-scan" and a version byte).
const SCAN_DOMAIN: u64 = 0x6766_2d73_6361_6e01;

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijection that spreads every input bit.
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of all scan rays of one sample; [`DirectionStream::face`] gives the rays of one face.
#[derive(Debug, Clone)]
pub struct DirectionStream {
    key: [u8; 32],
}

impl DirectionStream {
    pub fn new(seed: u64) -> Self {
        let mut key = [0u8; 32];
        let mut s = seed ^ SCAN_DOMAIN;
        for chunk in key.chunks_exact_mut(8) {
            s = mix64(s);
            chunk.copy_from_slice(&s.to_le_bytes());
        }
        Self { key }
    }

    /// The ray directions of face `face`, an endless iterator of unit vectors.
    pub fn face(&self, face: u32) -> FaceDirections {
        let mut rng = ChaCha8Rng::from_seed(self.key);
        rng.set_stream(u64::from(face));
        FaceDirections { rng }
    }
}

/// Unit directions, uniform on the sphere, from one face's generator.
#[derive(Debug, Clone)]
pub struct FaceDirections {
    rng: ChaCha8Rng,
}

impl Iterator for FaceDirections {
    type Item = Vec3;

    fn next(&mut self) -> Option<Vec3> {
        // Accepts pi/6 of the cube's volume, so about 1.9 tries per direction. The lower bound keeps the
        // normalisation well conditioned; it rejects a vanishing fraction (1e-9) of the ball, isotropically.
        loop {
            let v = Vec3::new(
                self.rng.gen::<f64>() * 2.0 - 1.0,
                self.rng.gen::<f64>() * 2.0 - 1.0,
                self.rng.gen::<f64>() * 2.0 - 1.0,
            );
            let l2 = v.length_squared();
            if l2 <= 1.0 && l2 > 1e-6 {
                return Some(v / l2.sqrt());
            }
        }
    }
}

/// The first `rays` directions of face `face` for sample seed `seed` (what the scan shoots, before any early
/// exit).
pub fn face_directions(seed: u64, face: u32, rays: u32) -> Vec<Vec3> {
    DirectionStream::new(seed).face(face).take(rays as usize).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_are_unit_seeded_and_per_face() {
        let a = face_directions(7, 3, 30);
        assert_eq!(a.len(), 30);
        assert!(a.iter().all(|d| (d.length() - 1.0).abs() < 1e-15));
        assert_eq!(a, face_directions(7, 3, 30), "a pure function of (seed, face)");
        assert_ne!(a, face_directions(7, 4, 30), "faces differ");
        assert_ne!(a, face_directions(8, 3, 30), "seeds differ");
        // A face's stream does not depend on how many rays another face drew, or on the order of faces.
        let s = DirectionStream::new(7);
        let _ = s.face(2).take(1000).count();
        assert_eq!(s.face(3).take(30).collect::<Vec<_>>(), a);
    }

    #[test]
    fn directions_are_isotropic() {
        // Mean of uniform unit vectors is 0 (sd 1/sqrt(3n) per axis), second moments 1/3 each.
        let n = 30_000;
        let s = DirectionStream::new(1);
        let dirs: Vec<Vec3> = (0..1000).flat_map(|f| s.face(f).take(n / 1000)).collect();
        let mean = dirs.iter().copied().sum::<Vec3>() / n as f64;
        assert!(mean.abs().max_element() < 4.0 / (3.0 * n as f64).sqrt(), "mean {mean}");
        let sq = dirs.iter().map(|d| *d * *d).sum::<Vec3>() / n as f64;
        assert!((sq - Vec3::splat(1.0 / 3.0)).abs().max_element() < 0.01, "second moments {sq}");
    }
}
