//! Photometric effects turning a [`LinearImage`] into an 8-bit picture like a camera's.
//!
//! Order (as in a camera): illumination × colour cast → optical blur → sensor noise →
//! 8-bit quantisation → JPEG compression.

use super::{check, Colour, LinearImage, SynthError};
use image::{GrayImage, ImageBuffer, Pixel, Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

/// Scene illumination as a multiplicative gain field over the image:
/// `gain · (1 + gradient · s) · (1 − vignetting · ρ²)`, where s ∈ [−1, 1] is the position along
/// `direction_deg` (0° = +u, 90° = +v) and ρ the distance from the image centre, both relative
/// to the half diagonal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Illumination {
    /// Overall gain (≥ 0; 1 = none).
    pub gain: f32,
    /// Linear gradient across the image, in [−1, 1] (0 = none).
    pub gradient: f32,
    /// Direction of the gradient (°; 0° = +u, 90° = +v).
    pub direction_deg: f32,
    /// Vignetting: relative loss at the half diagonal, in [0, 1] (0 = none).
    pub vignetting: f32,
}

impl Default for Illumination {
    fn default() -> Illumination {
        Illumination {
            gain: 1.0,
            gradient: 0.0,
            direction_deg: 0.0,
            vignetting: 0.0,
        }
    }
}

/// Photometric settings; the default is an ideal camera (no effect beyond quantisation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Photometric {
    /// Gain field over the image (gain, gradient, vignetting).
    pub illumination: Illumination,
    /// Per-channel gains (a white-balance error); grey = none.
    pub colour_cast: Colour,
    /// Gaussian blur standard deviation (px); 0 = none.
    pub blur_sigma_px: f64,
    /// Additive Gaussian noise standard deviation in 8-bit levels (0…255 scale); 0 = none.
    pub noise_sigma_levels: f32,
    /// JPEG round trip at this quality (1…100); `None` = lossless.
    pub jpeg_quality: Option<u8>,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for Photometric {
    fn default() -> Photometric {
        Photometric {
            illumination: Illumination::default(),
            colour_cast: Colour::WHITE,
            blur_sigma_px: 0.0,
            noise_sigma_levels: 0.0,
            jpeg_quality: None,
            seed: 0,
        }
    }
}

impl Photometric {
    fn validate(&self) -> Result<(), SynthError> {
        let il = &self.illumination;
        check(
            "illumination.gain",
            il.gain as f64,
            il.gain >= 0.0,
            "must be ≥ 0",
        )?;
        check(
            "illumination.gradient",
            il.gradient as f64,
            il.gradient.abs() <= 1.0,
            "must lie in [−1, 1]",
        )?;
        check(
            "illumination.direction_deg",
            il.direction_deg as f64,
            true,
            "must be finite",
        )?;
        check(
            "illumination.vignetting",
            il.vignetting as f64,
            (0.0..=1.0).contains(&il.vignetting),
            "must lie in [0, 1]",
        )?;
        for (name, v) in [
            ("colour_cast.r", self.colour_cast.r),
            ("colour_cast.g", self.colour_cast.g),
            ("colour_cast.b", self.colour_cast.b),
        ] {
            check(name, v as f64, v >= 0.0, "must be ≥ 0")?;
        }
        check(
            "blur_sigma_px",
            self.blur_sigma_px,
            (0.0..=50.0).contains(&self.blur_sigma_px),
            "must lie in [0, 50]",
        )?;
        check(
            "noise_sigma_levels",
            self.noise_sigma_levels as f64,
            self.noise_sigma_levels >= 0.0,
            "must be ≥ 0",
        )?;
        if let Some(q) = self.jpeg_quality {
            check(
                "jpeg_quality",
                q as f64,
                (1..=100).contains(&q),
                "must be 1…100",
            )?;
        }
        Ok(())
    }

    /// The 8-bit RGB picture.
    pub fn develop_rgb(&self, img: &LinearImage) -> Result<RgbImage, SynthError> {
        self.validate()?;
        let lit = self.lit(img);
        let planes: Vec<Vec<f32>> = (0..3)
            .into_par_iter()
            .map(|ch| {
                let p: Vec<f32> = lit.iter().map(|c| [c.r, c.g, c.b][ch]).collect();
                let p = blur(
                    &p,
                    img.width as usize,
                    img.height as usize,
                    self.blur_sigma_px,
                );
                self.noise_and_quantise(p, img.width as usize, ch as u64)
            })
            .collect();
        let mut out = RgbImage::new(img.width, img.height);
        for (i, px) in out.pixels_mut().enumerate() {
            *px = Rgb([planes[0][i] as u8, planes[1][i] as u8, planes[2][i] as u8]);
        }
        self.jpeg(out)
    }

    /// The 8-bit grey picture (BT.601 luma of the lit image, then blur, noise, JPEG).
    pub fn develop_gray(&self, img: &LinearImage) -> Result<GrayImage, SynthError> {
        self.validate()?;
        let p: Vec<f32> = self.lit(img).iter().map(Colour::luma).collect();
        let p = blur(
            &p,
            img.width as usize,
            img.height as usize,
            self.blur_sigma_px,
        );
        let q = self.noise_and_quantise(p, img.width as usize, 0);
        let out = GrayImage::from_raw(
            img.width,
            img.height,
            q.into_iter().map(|v| v as u8).collect(),
        )
        .expect("buffer has width × height values");
        self.jpeg(out)
    }

    fn lit(&self, img: &LinearImage) -> Vec<Colour> {
        let il = self.illumination;
        let (w, h) = (img.width as f32, img.height as f32);
        let (u0, v0) = ((w - 1.0) / 2.0, (h - 1.0) / 2.0);
        let half_diag = (u0 * u0 + v0 * v0).sqrt().max(1.0);
        let (sn, cs) = il.direction_deg.to_radians().sin_cos();
        img.pixels
            .par_iter()
            .enumerate()
            .map(|(i, c)| {
                let (u, v) = (
                    (i % img.width as usize) as f32 - u0,
                    (i / img.width as usize) as f32 - v0,
                );
                let s = (u * cs + v * sn) / half_diag;
                let rho2 = (u * u + v * v) / (half_diag * half_diag);
                let g = il.gain * (1.0 + il.gradient * s) * (1.0 - il.vignetting * rho2);
                c.tint(self.colour_cast) * g
            })
            .collect()
    }

    /// Linear radiance (sRGB-decoded display colours) × the illumination field and colour
    /// cast: the input of [`SensorPipeline`](super::SensorPipeline).
    pub fn lit_linear(&self, img: &LinearImage) -> Vec<Colour> {
        let decoded = LinearImage {
            width: img.width,
            height: img.height,
            pixels: img
                .pixels
                .iter()
                .map(|c| super::sensor::colour_to_linear(*c))
                .collect(),
        };
        self.lit(&decoded)
    }

    /// Adds noise (one ChaCha8 stream per (row, channel)) and rounds to 0…255 levels.
    fn noise_and_quantise(&self, plane: Vec<f32>, width: usize, channel: u64) -> Vec<f32> {
        let sigma = self.noise_sigma_levels;
        let mut plane = plane;
        plane
            .par_chunks_mut(width)
            .enumerate()
            .for_each(|(row, values)| {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
                rng.set_stream(row as u64 * 4 + channel);
                let normal =
                    Normal::new(0.0f32, sigma.max(f32::MIN_POSITIVE)).expect("σ ≥ 0 checked");
                for v in values.iter_mut() {
                    let n = if sigma > 0.0 {
                        normal.sample(&mut rng)
                    } else {
                        0.0
                    };
                    *v = quantise(*v * 255.0 + n);
                }
            });
        plane
    }

    fn jpeg<P>(&self, img: ImageBuffer<P, Vec<u8>>) -> Result<ImageBuffer<P, Vec<u8>>, SynthError>
    where
        P: Pixel<Subpixel = u8> + image::PixelWithColorType,
        ImageBuffer<P, Vec<u8>>: FromDynamic,
    {
        let Some(q) = self.jpeg_quality else {
            return Ok(img);
        };
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, q)
            .encode_image(&img)
            .map_err(|e| SynthError::Jpeg(e.to_string()))?;
        let back = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
            .map_err(|e| SynthError::Jpeg(e.to_string()))?;
        Ok(FromDynamic::from_dynamic(back))
    }
}

/// Converts a decoded picture back to the buffer type it was encoded from.
pub trait FromDynamic {
    fn from_dynamic(d: image::DynamicImage) -> Self;
}

impl FromDynamic for GrayImage {
    fn from_dynamic(d: image::DynamicImage) -> GrayImage {
        d.into_luma8()
    }
}

impl FromDynamic for RgbImage {
    fn from_dynamic(d: image::DynamicImage) -> RgbImage {
        d.into_rgb8()
    }
}

/// The 1-D kernel of [`blur`] (normalised samples of the Gaussian at −r…r) and r.
fn gauss_kernel(sigma: f64) -> (Vec<f32>, usize) {
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= s);
    (k, r as usize)
}

/// Separable Gaussian blur with clamped borders; σ below 0.05 px is a no-op.
///
/// Each output is the sum k₀·p₋ᵣ + k₁·p₋ᵣ₊₁ + … in that order (so the result does not depend
/// on how the loops run); the loops run over whole rows, tap by tap, so that the compiler
/// can vectorise them across pixels, with the clamped borders handled apart.
pub(super) fn blur(p: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    if sigma < 0.05 {
        return p.to_vec();
    }
    let (k, r) = gauss_kernel(sigma);
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let mut tmp = vec![0.0f32; p.len()];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let src = &p[y * w..(y + 1) * w];
        let border = |x: usize| -> f32 {
            let mut acc = k[0] * src[clamp(x as isize - r as isize, w)];
            for (j, kv) in k.iter().enumerate().skip(1) {
                acc += kv * src[clamp(x as isize + j as isize - r as isize, w)];
            }
            acc
        };
        if w > 2 * r {
            let inner = &mut row[r..w - r];
            let n = inner.len();
            for (o, s) in inner.iter_mut().zip(&src[..n]) {
                *o = k[0] * s;
            }
            for (j, kv) in k.iter().enumerate().skip(1) {
                for (o, s) in inner.iter_mut().zip(&src[j..j + n]) {
                    *o += kv * s;
                }
            }
            for x in (0..r).chain(w - r..w) {
                row[x] = border(x);
            }
        } else {
            for (x, o) in row.iter_mut().enumerate() {
                *o = border(x);
            }
        }
    });
    let mut out = vec![0.0f32; p.len()];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let src = |j: usize| {
            let q = clamp(y as isize + j as isize - r as isize, h);
            &tmp[q * w..(q + 1) * w]
        };
        for (o, s) in row.iter_mut().zip(src(0)) {
            *o = k[0] * s;
        }
        for (j, kv) in k.iter().enumerate().skip(1) {
            for (o, s) in row.iter_mut().zip(src(j)) {
                *o += kv * s;
            }
        }
    });
    out
}

/// `x.round().clamp(0.0, 255.0)` (rounding half away from zero), exactly, for every x but
/// NaN (→ 0, which the 8-bit cast makes of NaN as well), without the libm call: for
/// 0 < x < 254.5 the truncation t is floor(x) and x − t is exact.
#[inline]
fn quantise(x: f32) -> f32 {
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    if x >= 254.5 {
        return 255.0;
    }
    let t = x as i32 as f32;
    // Branch-free: the fraction is as likely ≥ ½ as not.
    t + ((x - t >= 0.5) as u8) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> LinearImage {
        let mut img = LinearImage::new(40, 30, Colour::grey(0.5));
        for (i, p) in img.pixels.iter_mut().enumerate() {
            if i % 40 >= 20 {
                *p = Colour::WHITE;
            }
        }
        img
    }

    /// The blur as first written (a clamped index per tap): the reference of [`blur`].
    fn blur_reference(p: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
        let (k, r) = gauss_kernel(sigma);
        let r = r as isize;
        let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
        let mut tmp = vec![0.0f32; p.len()];
        for y in 0..h {
            for x in 0..w {
                tmp[y * w + x] = k
                    .iter()
                    .enumerate()
                    .map(|(j, kv)| kv * p[y * w + clamp(x as isize + j as isize - r, w)])
                    .sum();
            }
        }
        let mut out = vec![0.0f32; p.len()];
        for y in 0..h {
            for x in 0..w {
                out[y * w + x] = k
                    .iter()
                    .enumerate()
                    .map(|(j, kv)| kv * tmp[clamp(y as isize + j as isize - r, h) * w + x])
                    .sum();
            }
        }
        out
    }

    #[test]
    fn blur_equals_its_reference_bit_for_bit() {
        // Images narrower and wider than the kernel, several σ.
        for (w, h) in [(37, 23), (5, 9), (2, 3)] {
            let p: Vec<f32> = (0..w * h)
                .map(|i| ((i * 7919 % 1000) as f32 / 999.0).powf(1.7))
                .collect();
            for sigma in [0.5, 0.8, 1.5, 3.0] {
                let (a, b) = (blur(&p, w, h, sigma), blur_reference(&p, w, h, sigma));
                assert!(
                    a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{w}×{h}, σ {sigma}"
                );
            }
        }
    }

    #[test]
    fn quantise_is_round_then_clamp() {
        let mut x = -3.0f32;
        while x < 260.0 {
            for v in [x, x.next_up(), x.next_down()] {
                assert_eq!(quantise(v), v.round().clamp(0.0, 255.0), "{v}");
            }
            x += 0.125;
        }
        for v in [
            0.49999997f32,
            0.5,
            254.49998,
            254.5,
            1e9,
            -1e9,
            f32::INFINITY,
        ] {
            assert_eq!(quantise(v), v.round().clamp(0.0, 255.0), "{v}");
        }
        assert_eq!(quantise(f32::NAN) as u8, f32::NAN.round() as u8);
    }

    #[test]
    fn ideal_camera_quantises_exactly() {
        let g = Photometric::default().develop_gray(&ramp()).unwrap();
        assert_eq!(g.get_pixel(0, 0).0[0], 128); // 0.5 · 255 = 127.5 → 128
        assert_eq!(g.get_pixel(39, 29).0[0], 255);
    }

    #[test]
    fn noise_has_the_requested_sigma_and_is_deterministic() {
        let flat = LinearImage::new(200, 100, Colour::grey(0.5));
        let ph = Photometric {
            noise_sigma_levels: 4.0,
            seed: 7,
            ..Default::default()
        };
        let a = ph.develop_gray(&flat).unwrap();
        let b = ph.develop_gray(&flat).unwrap();
        assert_eq!(a, b, "same seed, same picture");
        let vals: Vec<f64> = a.pixels().map(|p| p.0[0] as f64).collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / vals.len() as f64).sqrt();
        // 20 000 samples: σ's standard error ≈ 4/√40000 = 0.02; quantisation adds 1/12 variance.
        assert!(
            (sd - (16.0f64 + 1.0 / 12.0).sqrt()).abs() < 0.1,
            "noise sd {sd} levels"
        );
        assert!((mean - 127.5).abs() < 0.2, "mean {mean}");
        let c = Photometric { seed: 8, ..ph }.develop_gray(&flat).unwrap();
        assert_ne!(a, c);
    }

    #[test]
    fn blur_preserves_mean_and_smooths_edge() {
        let ph = Photometric {
            blur_sigma_px: 1.5,
            ..Default::default()
        };
        let g = ph.develop_gray(&ramp()).unwrap();
        let e = |x| g.get_pixel(x, 15).0[0];
        assert!(
            e(19) > 128 && e(19) < 191 && e(20) > 191 && e(20) < 255,
            "edge {} {}",
            e(19),
            e(20)
        );
        assert_eq!(e(0), 128);
    }

    #[test]
    fn gradient_cast_and_jpeg() {
        let flat = LinearImage::new(64, 32, Colour::grey(0.5));
        let ph = Photometric {
            illumination: Illumination {
                gradient: 0.5,
                ..Default::default()
            },
            colour_cast: Colour::rgb(1.0, 0.8, 0.6),
            jpeg_quality: Some(90),
            ..Default::default()
        };
        let rgb = ph.develop_rgb(&flat).unwrap();
        let (l, r) = (rgb.get_pixel(0, 16).0, rgb.get_pixel(63, 16).0);
        assert!(r[0] > l[0] + 60, "gradient left {l:?} right {r:?}");
        assert!(l[0] > l[1] && l[1] > l[2], "cast {l:?}");
        let bad = Photometric {
            jpeg_quality: Some(0),
            ..Default::default()
        };
        assert!(bad
            .develop_rgb(&flat)
            .unwrap_err()
            .to_string()
            .contains("jpeg_quality = 0"));
    }
}
