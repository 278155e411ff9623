//! RGB colour with channels in 0…1.

use std::ops::{Add, Mul};

/// An RGB colour, each channel 0…1 (1 = 8-bit value 255).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Colour {
    /// Red, 0…1.
    pub r: f32,
    /// Green, 0…1.
    pub g: f32,
    /// Blue, 0…1.
    pub b: f32,
}

impl Colour {
    /// All channels 0.
    pub const BLACK: Colour = Colour {
        r: 0.0,
        g: 0.0,
        b: 0.0,
    };
    /// All channels 1.
    pub const WHITE: Colour = Colour {
        r: 1.0,
        g: 1.0,
        b: 1.0,
    };

    /// From channel values in 0…1.
    pub const fn rgb(r: f32, g: f32, b: f32) -> Colour {
        Colour { r, g, b }
    }

    /// A grey level (all channels equal).
    pub const fn grey(v: f32) -> Colour {
        Colour { r: v, g: v, b: v }
    }

    /// From 8-bit channel values.
    pub fn from_rgb8(r: u8, g: u8, b: u8) -> Colour {
        Colour::rgb(r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0)
    }

    /// Luma by ITU-R BT.601 weights (what OpenCV's `cvtColor(RGB2GRAY)` uses).
    pub fn luma(&self) -> f32 {
        0.299 * self.r + 0.587 * self.g + 0.114 * self.b
    }

    /// Channel-wise product.
    pub fn tint(self, o: Colour) -> Colour {
        Colour::rgb(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}

impl Add for Colour {
    type Output = Colour;
    fn add(self, o: Colour) -> Colour {
        Colour::rgb(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}

impl Mul<f32> for Colour {
    type Output = Colour;
    fn mul(self, k: f32) -> Colour {
        Colour::rgb(self.r * k, self.g * k, self.b * k)
    }
}
