//! A camera's image formation as a phone or machine-vision camera does it, after the
//! renderer's geometry: lens effects, a Bayer sensor with photon shot noise and read noise,
//! demosaicing, and the processing that turns the raw samples into an 8-bit picture.
//!
//! [`Photometric`](super::Photometric) is the simple model (additive Gaussian noise on the
//! finished RGB image); [`SensorPipeline`] models the physics behind the noise, colour and
//! sharpness of real photographs of the rig, each effect with its physical parameter:
//!
//! 1. **Scene radiance.** The renderer's colours are display values (what an ideal camera
//!    would write); they are decoded with the sRGB transfer function into linear radiance,
//!    scaled by the [`Illumination`](super::Illumination) field and the colour cast. A
//!    specular highlight may exceed white (it is brighter than the white pattern).
//! 2. **Natural vignetting**: irradiance falls as cos⁴ of the field angle θ, tan θ = r / f
//!    (`natural_vignetting`).
//! 3. **Tilted focus**: the plane of best focus is not the pattern's plane, so the defocus
//!    blur grows across the image: a Gaussian of σ(s) = |`focus_sigma_px` +
//!    `focus_tilt_sigma_px` · s| px, s ∈ [−1, 1] the position along `focus_tilt_direction_deg`
//!    in units of the half diagonal (blurred at levels 0.15 px apart, interpolated per pixel).
//! 4. **Lateral chromatic aberration**: the lens magnifies red more and blue less than green;
//!    `lateral_ca_px` is how far red lies outward (blue inward) of green at the half diagonal,
//!    growing linearly from the principal point.
//! 5. **Sensor**: each pixel sees one colour of an RGGB Bayer mosaic (`bayer`; `None` = three
//!    full planes, as a 3-chip camera). Its signal in electrons is radiance × `white_level_e`
//!    (white → `white_level_e`); photon shot noise is Poisson (normal with variance = signal,
//!    accurate above a few electrons), read noise Gaussian of `read_noise_e`; the well clips at
//!    `full_well_e` (a highlight above it is flat: clipped), and an ADC of `adc_bits` quantises.
//! 6. **Demosaicing** by OpenCV ([`crate::cv::demosaic`]).
//! 7. **Processing** (as a phone's ISP): lens-shading correction undoes `shading_correction`
//!    of the natural vignetting (amplifying the noise in the corners), highlights are clipped to
//!    white, a chroma denoise blurs the colour-difference planes by `chroma_denoise_sigma_px`,
//!    the sRGB transfer function encodes, an S-curve y − c·sin(2πy)/(2π) adds contrast
//!    (`tone_contrast`, slope 1 + c at mid-grey), and an unsharp mask on luma sharpens
//!    (Y + `sharpen_amount`·(Y − G_σ ∗ Y), σ = `sharpen_sigma_px`), which leaves the halos of
//!    phone pictures around every edge. Quantised to 8 bits; JPEG is applied by the caller.
//!
//! Deterministic: the noise uses ChaCha8 streams keyed by (seed, row).

use super::{check, Colour, LinearImage, Photometric, SynthError};
use crate::camera::CameraModel;
pub use crate::cv::demosaic::Demosaic;
use image::{Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// The physical camera pipeline (see the module docs for each parameter's meaning).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPipeline {
    /// Irradiance falls as cos⁴ of the field angle (step 2).
    pub natural_vignetting: bool,
    /// Fraction (0…1) of the natural vignetting the processing corrects.
    pub shading_correction: f32,
    /// Defocus blur σ at the image centre (px, step 3).
    pub focus_sigma_px: f32,
    /// Growth of the defocus σ from the centre to the half diagonal along the tilt direction (px).
    pub focus_tilt_sigma_px: f32,
    /// Direction of the focus tilt in the image (°, from +x towards +y).
    pub focus_tilt_direction_deg: f32,
    /// How far red lies outward (blue inward) of green at the half diagonal (px, step 4).
    pub lateral_ca_px: f32,
    /// The Bayer mosaic and its demosaicing; `None` = three full colour planes (step 5).
    pub bayer: Option<Demosaic>,
    /// Electrons at the exposure's white level.
    pub white_level_e: f32,
    /// Electrons at which a pixel saturates (≥ `white_level_e`).
    pub full_well_e: f32,
    /// Read noise σ (electrons).
    pub read_noise_e: f32,
    /// ADC resolution (bits).
    pub adc_bits: u32,
    /// Chroma denoise: blur σ of the colour-difference planes (px, step 7).
    pub chroma_denoise_sigma_px: f32,
    /// S-curve contrast c (slope 1 + c at mid-grey; 0 = none).
    pub tone_contrast: f32,
    /// Unsharp-mask amount on luma (0 = none).
    pub sharpen_amount: f32,
    /// Unsharp-mask Gaussian σ (px).
    pub sharpen_sigma_px: f32,
}

impl SensorPipeline {
    /// A phone-like camera: a 1 µm-pixel sensor exposed to ≈ 3000 e⁻ at white (full well
    /// 3400 e⁻, so highlights 13 % over white clip), 2.5 e⁻ read noise, 10-bit ADC, bilinear
    /// demosaicing (the strongest fringes OpenCV offers), 75 % lens-shading correction, 0.8 px
    /// of lateral colour at the corner, focus σ 0.35…1.15 px across the frame, chroma denoise
    /// 1.2 px, S-curve 0.2, unsharp mask 0.7 at σ 1 px.
    pub fn phone() -> SensorPipeline {
        SensorPipeline {
            natural_vignetting: true,
            shading_correction: 0.75,
            focus_sigma_px: 0.75,
            focus_tilt_sigma_px: 0.4,
            focus_tilt_direction_deg: 20.0,
            lateral_ca_px: 0.8,
            bayer: Some(Demosaic::Bilinear),
            white_level_e: 3000.0,
            full_well_e: 3400.0,
            read_noise_e: 2.5,
            adc_bits: 10,
            chroma_denoise_sigma_px: 1.2,
            tone_contrast: 0.2,
            sharpen_amount: 0.7,
            sharpen_sigma_px: 1.0,
        }
    }

    fn validate(&self) -> Result<(), SynthError> {
        check(
            "shading_correction",
            self.shading_correction as f64,
            (0.0..=1.0).contains(&self.shading_correction),
            "must lie in [0, 1]",
        )?;
        check(
            "focus_sigma_px",
            self.focus_sigma_px as f64,
            self.focus_sigma_px.abs() <= 20.0 && self.focus_tilt_sigma_px.abs() <= 20.0,
            "focus σ and its tilt must lie in [−20, 20] px",
        )?;
        check(
            "focus_tilt_direction_deg",
            self.focus_tilt_direction_deg as f64,
            true,
            "must be finite",
        )?;
        check(
            "lateral_ca_px",
            self.lateral_ca_px as f64,
            self.lateral_ca_px.abs() <= 20.0,
            "must lie in [−20, 20] px",
        )?;
        check(
            "white_level_e",
            self.white_level_e as f64,
            self.white_level_e >= 1.0 && self.full_well_e >= self.white_level_e,
            "must be ≥ 1 e⁻ and ≤ full_well_e",
        )?;
        check(
            "read_noise_e",
            self.read_noise_e as f64,
            self.read_noise_e >= 0.0,
            "must be ≥ 0",
        )?;
        check(
            "adc_bits",
            self.adc_bits as f64,
            (8..=16).contains(&self.adc_bits),
            "must be 8…16",
        )?;
        for (name, v) in [
            ("chroma_denoise_sigma_px", self.chroma_denoise_sigma_px),
            ("sharpen_sigma_px", self.sharpen_sigma_px),
        ] {
            check(
                name,
                v as f64,
                (0.0..=20.0).contains(&v),
                "must lie in [0, 20]",
            )?;
        }
        check(
            "tone_contrast",
            self.tone_contrast as f64,
            (0.0..=0.9).contains(&self.tone_contrast),
            "must lie in [0, 0.9]",
        )?;
        check(
            "sharpen_amount",
            self.sharpen_amount as f64,
            (0.0..=5.0).contains(&self.sharpen_amount),
            "must lie in [0, 5]",
        )
    }

    /// The 8-bit picture of `img` seen through `camera` (for its focal length and principal
    /// point); `light` gives the illumination, colour cast and noise seed (its blur, noise and
    /// JPEG settings are not used here).
    pub fn develop(
        &self,
        img: &LinearImage,
        camera: &CameraModel,
        light: &Photometric,
    ) -> Result<RgbImage, SynthError> {
        self.validate()?;
        let (w, h) = (img.width as usize, img.height as usize);
        let (cx, cy) = (camera.cx_px as f32, camera.cy_px as f32);
        let f = camera.fx_px as f32;
        let half_diag = (((w * w + h * h) as f32).sqrt() / 2.0).max(1.0);
        let optics = Optics {
            w,
            h,
            cx,
            cy,
            f,
            half_diag,
        };
        let planes = self.radiance(&optics, img, light);
        let planes = self.defocus(&optics, planes);
        let planes = self.lateral_ca(&optics, planes);
        let rgb_dn = self.expose(&optics, &planes, light.seed)?;
        let lin = self.correct(&optics, &rgb_dn);
        let enc = self.encode(&optics, &lin);
        let mut out = RgbImage::new(img.width, img.height);
        for (o, p) in out.pixels_mut().zip(&enc) {
            let q = |v: f32| (v * 255.0).round().clamp(0.0, 255.0) as u8;
            *o = Rgb([q(p[0]), q(p[1]), q(p[2])]);
        }
        Ok(out)
    }

    /// cos⁴ of pixel `i`'s field angle (natural vignetting), 1 without it.
    fn cos4(&self, o: &Optics, i: usize) -> f32 {
        let (w, cx, cy, f) = (o.w, o.cx, o.cy, o.f);
        if !self.natural_vignetting {
            return 1.0;
        }
        let (u, v) = ((i % w) as f32 - cx, (i / w) as f32 - cy);
        let t2 = (u * u + v * v) / (f * f);
        1.0 / ((1.0 + t2) * (1.0 + t2))
    }

    /// Steps 1–2: the linear radiance planes (R, G, B) of `img`.
    fn radiance(&self, o: &Optics, img: &LinearImage, light: &Photometric) -> Vec<Vec<f32>> {
        // 1–2. Linear radiance with illumination, cast and natural vignetting.
        let lit = light.lit_linear(img);
        (0..3)
            .map(|ch| {
                lit.iter()
                    .enumerate()
                    .map(|(i, c)| [c.r, c.g, c.b][ch] * self.cos4(o, i))
                    .collect()
            })
            .collect()
    }

    /// Step 3: the planes blurred by the tilted focus.
    fn defocus(&self, o: &Optics, planes: Vec<Vec<f32>>) -> Vec<Vec<f32>> {
        let (w, h, cx, cy, half_diag) = (o.w, o.h, o.cx, o.cy, o.half_diag);
        // 3. Tilted focus.
        let (sn, cs) = self.focus_tilt_direction_deg.to_radians().sin_cos();
        let sigma_at = |i: usize| -> f32 {
            let (u, v) = ((i % w) as f32 - cx, (i / w) as f32 - cy);
            (self.focus_sigma_px + self.focus_tilt_sigma_px * (u * cs + v * sn) / half_diag).abs()
        };
        let sigma: Vec<f32> = (0..w * h).map(sigma_at).collect();
        planes
            .into_par_iter()
            .map(|p| varying_blur(&p, w, h, &sigma))
            .collect()
    }

    /// Step 4: the red and blue planes resampled for lateral chromatic aberration.
    fn lateral_ca(&self, o: &Optics, mut planes: Vec<Vec<f32>>) -> Vec<Vec<f32>> {
        let (w, h, cx, cy, half_diag) = (o.w, o.h, o.cx, o.cy, o.half_diag);
        // 4. Lateral chromatic aberration: red sampled from a demagnified position (so its
        // image lies outward), blue from a magnified one.
        let k = self.lateral_ca_px / half_diag;
        for (ch, scale) in [(0usize, 1.0 / (1.0 + k)), (2, 1.0 / (1.0 - k))] {
            planes[ch] = radial_resample(&planes[ch], w, h, cx, cy, scale);
        }
        planes
    }

    /// ADC counts per electron.
    fn dn_per_e(&self) -> f32 {
        let levels = ((1u32 << self.adc_bits) - 1) as f32;
        levels / self.full_well_e
    }

    /// One pixel's ADC count for `radiance` (white = 1): electrons, shot and read noise,
    /// clipping at the full well.
    fn read_out(&self, rng: &mut ChaCha8Rng, radiance: f32, dn_per_e: f32) -> u16 {
        let e = (radiance * self.white_level_e).max(0.0);
        let z: f32 = StandardNormal.sample(rng);
        let r: f32 = StandardNormal.sample(rng);
        let n = e + z * e.sqrt() + r * self.read_noise_e;
        (n.clamp(0.0, self.full_well_e) * dn_per_e).round() as u16
    }

    /// Steps 5–6: the sensor's counts, interleaved RGB per pixel (demosaiced from the Bayer
    /// mosaic, or read from three full planes).
    fn expose(&self, o: &Optics, planes: &[Vec<f32>], seed: u64) -> Result<Vec<u16>, SynthError> {
        let (w, h) = (o.w, o.h);
        // 5. Sensor: electrons, shot and read noise, clipping, ADC.
        let dn_per_e = self.dn_per_e();
        let mut raw_rgb: Vec<Vec<u16>> = Vec::new();
        let sample =
            |rng: &mut ChaCha8Rng, radiance: f32| -> u16 { self.read_out(rng, radiance, dn_per_e) };
        Ok(match self.bayer {
            Some(method) => {
                let mut raw = vec![0u16; w * h];
                raw.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    rng.set_stream(y as u64);
                    for (x, o) in row.iter_mut().enumerate() {
                        let ch = match (y % 2, x % 2) {
                            (0, 0) => 0,
                            (1, 1) => 2,
                            _ => 1,
                        };
                        *o = sample(&mut rng, planes[ch][y * w + x]);
                    }
                });
                crate::cv::demosaic::demosaic_rggb(&raw, w as u32, h as u32, method)
                    .map_err(|e| SynthError::Jpeg(format!("demosaicing: {e}")))?
            }
            None => {
                for (ch, p) in planes.iter().enumerate() {
                    let mut out = vec![0u16; w * h];
                    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                        let mut rng = ChaCha8Rng::seed_from_u64(seed);
                        rng.set_stream(y as u64 * 4 + ch as u64);
                        for (x, o) in row.iter_mut().enumerate() {
                            *o = sample(&mut rng, p[y * w + x]);
                        }
                    });
                    raw_rgb.push(out);
                }
                (0..w * h)
                    .flat_map(|i| [raw_rgb[0][i], raw_rgb[1][i], raw_rgb[2][i]])
                    .collect()
            }
        })
    }

    /// Step 7's linear part: the counts back to radiance, lens-shading corrected, clipped at
    /// white and chroma-denoised.
    fn correct(&self, o: &Optics, rgb_dn: &[u16]) -> Vec<[f32; 3]> {
        let (w, h) = (o.w, o.h);
        // 7. Processing: back to radiance (white = 1), lens-shading correction, clip.
        let to_lin = 1.0 / (self.dn_per_e() * self.white_level_e);
        let mut lin: Vec<[f32; 3]> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let g = self.cos4(o, i).powf(-self.shading_correction) * to_lin;
                let px = &rgb_dn[i * 3..i * 3 + 3];
                [
                    (px[0] as f32 * g).min(1.0),
                    (px[1] as f32 * g).min(1.0),
                    (px[2] as f32 * g).min(1.0),
                ]
            })
            .collect();
        if self.chroma_denoise_sigma_px > 0.05 {
            chroma_denoise(&mut lin, w, h, self.chroma_denoise_sigma_px as f64);
        }
        lin
    }

    /// Step 7's encoding: sRGB, the S-curve and the unsharp mask on luma (display values 0…1).
    fn encode(&self, o: &Optics, lin: &[[f32; 3]]) -> Vec<[f32; 3]> {
        let (w, h) = (o.w, o.h);
        // sRGB encoding and the S-curve.
        let c = self.tone_contrast;
        let tone = |x: f32| -> f32 {
            let y = srgb_encode(x.clamp(0.0, 1.0));
            y - c * (std::f32::consts::TAU * y).sin() / std::f32::consts::TAU
        };
        let mut enc: Vec<[f32; 3]> = lin
            .par_iter()
            .map(|p| [tone(p[0]), tone(p[1]), tone(p[2])])
            .collect();
        if self.sharpen_amount > 0.0 && self.sharpen_sigma_px > 0.05 {
            let luma: Vec<f32> = enc
                .iter()
                .map(|p| 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2])
                .collect();
            let smooth = super::photometric::blur(&luma, w, h, self.sharpen_sigma_px as f64);
            let a = self.sharpen_amount;
            enc.par_iter_mut().enumerate().for_each(|(i, p)| {
                let d = a * (luma[i] - smooth[i]);
                for v in p.iter_mut() {
                    *v += d;
                }
            });
        }
        enc
    }
}

/// The picture's size (px), the camera's principal point and focal length (px) and the half
/// diagonal (px), for the effects that vary across the frame.
struct Optics {
    w: usize,
    h: usize,
    cx: f32,
    cy: f32,
    f: f32,
    half_diag: f32,
}

/// sRGB decoding (display value → linear), extended above 1 by the same power law.
pub fn srgb_decode(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB encoding (linear → display value).
pub fn srgb_encode(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Gaussian blur whose σ varies per pixel: the plane blurred at σ levels 0.15 px apart,
/// interpolated linearly between the two levels around each pixel's σ.
fn varying_blur(p: &[f32], w: usize, h: usize, sigma: &[f32]) -> Vec<f32> {
    const STEP: f32 = 0.15;
    let lo = sigma.iter().cloned().fold(f32::INFINITY, f32::min);
    let hi = sigma.iter().cloned().fold(0.0f32, f32::max);
    if hi.is_nan() || hi <= 0.05 {
        return p.to_vec();
    }
    let k0 = (lo / STEP).floor() as usize;
    let k1 = (hi / STEP).ceil() as usize;
    let levels: Vec<Vec<f32>> = (k0..=k1)
        .map(|k| super::photometric::blur(p, w, h, (k as f32 * STEP) as f64))
        .collect();
    (0..w * h)
        .map(|i| {
            let t = sigma[i] / STEP - k0 as f32;
            let a = (t.floor() as usize).min(levels.len() - 1);
            let b = (a + 1).min(levels.len() - 1);
            let f = t - a as f32;
            levels[a][i] * (1.0 - f) + levels[b][i] * f
        })
        .collect()
}

/// The plane sampled at (c + (x − c)·scale) bilinearly (clamped at the border).
fn radial_resample(p: &[f32], w: usize, h: usize, cx: f32, cy: f32, scale: f32) -> Vec<f32> {
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            let sx = (cx + (x as f32 - cx) * scale).clamp(0.0, (w - 1) as f32);
            let sy = (cy + (y as f32 - cy) * scale).clamp(0.0, (h - 1) as f32);
            let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
            let (fx, fy) = (sx - x0 as f32, sy - y0 as f32);
            let g = |xx: usize, yy: usize| p[yy * w + xx];
            *o = (1.0 - fy) * ((1.0 - fx) * g(x0, y0) + fx * g(x1, y0))
                + fy * ((1.0 - fx) * g(x0, y1) + fx * g(x1, y1));
        }
    });
    out
}

/// Blurs the colour differences R − Y and B − Y (Y = BT.601 luma) by σ, keeping Y.
fn chroma_denoise(px: &mut [[f32; 3]], w: usize, h: usize, sigma: f64) {
    let y: Vec<f32> = px
        .iter()
        .map(|p| 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2])
        .collect();
    let cr: Vec<f32> = px.iter().zip(&y).map(|(p, y)| p[0] - y).collect();
    let cb: Vec<f32> = px.iter().zip(&y).map(|(p, y)| p[2] - y).collect();
    let cr = super::photometric::blur(&cr, w, h, sigma);
    let cb = super::photometric::blur(&cb, w, h, sigma);
    for (i, p) in px.iter_mut().enumerate() {
        let r = y[i] + cr[i];
        let b = y[i] + cb[i];
        let g = (y[i] - 0.299 * r - 0.114 * b) / 0.587;
        *p = [r, g, b];
    }
}

/// Linear radiance of a display colour (sRGB decoding per channel).
pub fn colour_to_linear(c: Colour) -> Colour {
    Colour::rgb(srgb_decode(c.r), srgb_decode(c.g), srgb_decode(c.b))
}

/// Display colour of a linear radiance (sRGB encoding per channel; the inverse of
/// [`colour_to_linear`]).
pub fn colour_from_linear(c: Colour) -> Colour {
    Colour::rgb(srgb_encode(c.r), srgb_encode(c.g), srgb_encode(c.b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

    fn camera(w: u32, h: u32) -> CameraModel {
        CameraModel {
            fx_px: 1.2 * w as f64,
            fy_px: 1.2 * w as f64,
            cx_px: (w as f64 - 1.0) / 2.0,
            cy_px: (h as f64 - 1.0) / 2.0,
            skew_px: 0.0,
            distortion: Distortion::default(),
            width_px: w,
            height_px: h,
        }
    }

    fn ideal() -> SensorPipeline {
        SensorPipeline {
            natural_vignetting: false,
            shading_correction: 0.0,
            focus_sigma_px: 0.0,
            focus_tilt_sigma_px: 0.0,
            focus_tilt_direction_deg: 0.0,
            lateral_ca_px: 0.0,
            bayer: None,
            white_level_e: 1e7,
            full_well_e: 1e7,
            read_noise_e: 0.0,
            adc_bits: 16,
            chroma_denoise_sigma_px: 0.0,
            tone_contrast: 0.0,
            sharpen_amount: 0.0,
            sharpen_sigma_px: 0.0,
        }
    }

    /// With every effect off (and an enormous well, so shot noise vanishes) the pipeline
    /// writes the display colours back: the sRGB decoding and encoding invert each other.
    #[test]
    fn an_ideal_pipeline_reproduces_the_display_colours() {
        let img = LinearImage::new(8, 6, Colour::rgb(0.8, 0.08, 0.51));
        let out = ideal()
            .develop(&img, &camera(8, 6), &Photometric::default())
            .unwrap();
        let p = out.get_pixel(3, 3).0;
        assert_eq!(p, [204, 20, 130], "{p:?}");
    }

    /// Shot noise: the variance in electrons equals the mean (Poisson), read noise adds its
    /// square; measured on a flat grey through the linear part of the chain (3-chip, no
    /// processing): σ_e = √(signal + read²) within 5 %.
    #[test]
    fn shot_and_read_noise_follow_the_photon_transfer_curve() {
        let (w, h) = (200u32, 100u32);
        let grey = srgb_encode(0.25); // display value of 25 % radiance
        let img = LinearImage::new(w, h, Colour::grey(grey));
        let mut s = ideal();
        s.white_level_e = 4000.0;
        s.full_well_e = 4000.0;
        s.read_noise_e = 10.0;
        let light = Photometric {
            seed: 3,
            ..Default::default()
        };
        let out = s.develop(&img, &camera(w, h), &light).unwrap();
        // Back to electrons through the inverse of the encoding (8-bit rounding adds a little).
        let e: Vec<f64> = out
            .pixels()
            .map(|p| srgb_decode(p.0[1] as f32 / 255.0) as f64 * 4000.0)
            .collect();
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let sd = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
        let want = (1000.0f64 + 100.0).sqrt();
        assert!((mean / 1000.0 - 1.0).abs() < 0.01, "mean {mean} e⁻");
        assert!((sd / want - 1.0).abs() < 0.05, "σ {sd} e⁻ vs {want}");
    }

    /// Lateral colour: at the right edge red lies outward of green by ≈ lateral_ca_px × the
    /// fraction of the half diagonal; a white bar's red edge moves right, its blue edge left.
    #[test]
    fn lateral_chromatic_aberration_shifts_red_outward_and_blue_inward() {
        let (w, h) = (400u32, 100u32);
        let mut img = LinearImage::new(w, h, Colour::BLACK);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            if (i % w as usize) >= 350 {
                *p = Colour::WHITE;
            }
        }
        let mut s = ideal();
        s.lateral_ca_px = 4.0;
        let out = s
            .develop(&img, &camera(w, h), &Photometric::default())
            .unwrap();
        // The edge at x = 349.5, 150 px right of the centre; half diagonal ≈ 206 px →
        // shift ≈ 4 × 150/206 = 2.9 px.
        let edge = |ch: usize| -> f64 {
            (300..400)
                .map(|x| out.get_pixel(x, 50).0[ch] as f64 / 255.0)
                .sum::<f64>()
        };
        // Sum of the row from 300 = 100 − (edge position − 300): lower sum = edge further right.
        let (r, g, b) = (edge(0), edge(1), edge(2));
        assert!(g - r > 1.0 && b - g > 1.0, "red {r}, green {g}, blue {b}");
    }
}
