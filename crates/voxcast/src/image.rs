//! Images: RGBA f32 with straight (unassociated) alpha, row 0 at the top.

use glam::Vec4;

/// An RGBA f32 image. Colour is straight (not premultiplied); alpha is the accumulated
/// opacity (1 over an opaque background).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    width: usize,
    height: usize,
    pixels: Vec<Vec4>,
}

impl Image {
    /// An image of `width × height` transparent black pixels.
    pub fn new(width: usize, height: usize) -> Image {
        Image { width, height, pixels: vec![Vec4::ZERO; width * height] }
    }

    /// Builds an image from associated (premultiplied) pixels, row-major.
    pub fn from_associated(width: usize, height: usize, associated: Vec<Vec4>) -> Image {
        assert_eq!(associated.len(), width * height, "pixel count must match the size");
        let pixels = associated
            .into_iter()
            .map(|p| if p.w > 0.0 { (p.truncate() / p.w).extend(p.w) } else { Vec4::ZERO })
            .collect();
        Image { width, height, pixels }
    }

    /// An image of straight (unassociated) RGBA pixels, row-major, as [`Image::pixels`] gives
    /// them; `None` when the count is not `width × height`.
    pub fn from_straight(width: usize, height: usize, pixels: Vec<Vec4>) -> Option<Image> {
        (width.checked_mul(height) == Some(pixels.len())).then_some(Image { width, height, pixels })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Pixel (x, y), straight RGBA.
    pub fn pixel(&self, x: usize, y: usize) -> Vec4 {
        self.pixels[y * self.width + x]
    }
    /// All pixels, row-major.
    pub fn pixels(&self) -> &[Vec4] {
        &self.pixels
    }

    /// 8-bit RGBA, each channel `round(clamp(x, 0, 1)·255)`.
    pub fn to_rgba8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.to_array().map(|c| quantize(c, 255.0) as u8)).collect()
    }

    /// 16-bit RGBA, each channel `round(clamp(x, 0, 1)·65535)`.
    pub fn to_rgba16(&self) -> Vec<u16> {
        self.pixels.iter().flat_map(|p| p.to_array().map(|c| quantize(c, 65535.0) as u16)).collect()
    }
}

fn quantize(c: f32, max: f32) -> f32 {
    (c.clamp(0.0, 1.0) * max).round()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn associated_is_made_straight() {
        let img = Image::from_associated(1, 1, vec![Vec4::new(0.25, 0.0, 0.5, 0.5)]);
        assert_eq!(img.pixel(0, 0), Vec4::new(0.5, 0.0, 1.0, 0.5));
        assert_eq!(img.to_rgba8(), vec![128, 0, 255, 128]);
        let again = Image::from_straight(1, 1, img.pixels().to_vec()).unwrap();
        assert_eq!(again, img);
        assert!(Image::from_straight(2, 1, img.pixels().to_vec()).is_none());
    }
}
