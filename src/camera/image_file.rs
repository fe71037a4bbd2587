//! Image files, read so that a hostile one costs a line of error: through the guarded reader
//! (a regular file of at most [`MAX_IMAGE_FILE_BYTES`]), then its header's width and height
//! held against what the use allows ([`SizeRule`]) *before* anything is decoded: a PNG whose
//! header says 20000x20000 would otherwise take 2.4 GB and 14 s to be refused.
//!
//! The header is read by the `imagesize` crate: no dependencies, it reads only the header
//! bytes, and it knows the layouts that are easy to get wrong by hand (TIFF's IFDs in either
//! byte order, JPEG's marker walk past EXIF thumbnails to the first SOF, PNM's text header).
//! Only the formats OpenCV decodes for us and the rig uses are accepted: PNG, JPEG, BMP, TIFF
//! and PNM.
//!
//! Decoding ignores the EXIF orientation: the camera's calibration is in the sensor's own
//! pixel grid, and the decoded image must then have exactly the header's size.

use crate::files::{FileError, Guard, listing_error, read_bytes};
use opencv::core::{Mat, Vector};
use opencv::imgcodecs::{IMREAD_COLOR, IMREAD_GRAYSCALE, IMREAD_IGNORE_ORIENTATION, imdecode};
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// The largest image file read, bytes: an uncompressed 8-bit RGBA image of the largest frame
/// the config allows ([`crate::config::MAX_IMAGE_PX`], 33 MB) fits twice over.
pub const MAX_IMAGE_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// File name endings taken as images when a folder is listed.
pub const IMAGE_EXTENSIONS: [&str; 9] = [
    "png", "jpg", "jpeg", "bmp", "tif", "tiff", "ppm", "pgm", "pnm",
];

const IMAGE: Guard = Guard {
    wanted: "a PNG, JPEG, BMP, TIFF or PNM image",
    limit_bytes: MAX_IMAGE_FILE_BYTES,
};

/// What size an image may have, checked on its header before it is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SizeRule {
    /// The camera's size (`[camera]`): the calibration holds only for it.
    Camera { width_px: u32, height_px: u32 },
    /// Any size up to this (an image that sets the camera's size, or pixel-only detection).
    AtMost { width_px: u32, height_px: u32 },
}

impl SizeRule {
    /// The camera's size from the config.
    pub fn camera(camera: &crate::config::Camera) -> SizeRule {
        SizeRule::Camera {
            width_px: camera.width_px,
            height_px: camera.height_px,
        }
    }

    /// Up to the largest frame the config allows.
    pub fn at_most_max() -> SizeRule {
        let (width_px, height_px) = crate::config::MAX_IMAGE_PX;
        SizeRule::AtMost {
            width_px,
            height_px,
        }
    }

    fn check(self, file: &Path, width: u64, height: u64) -> Result<(), ImageError> {
        let ok = match self {
            SizeRule::Camera {
                width_px,
                height_px,
            } => (width, height) == (u64::from(width_px), u64::from(height_px)),
            SizeRule::AtMost {
                width_px,
                height_px,
            } => {
                (1..=u64::from(width_px)).contains(&width)
                    && (1..=u64::from(height_px)).contains(&height)
            }
        };
        if ok {
            Ok(())
        } else {
            Err(ImageError::Size {
                file: file.to_path_buf(),
                width,
                height,
                rule: self,
            })
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{0}")]
    File(#[from] FileError),
    #[error("{}: no image files ({}) in the folder", .dir.display(), IMAGE_EXTENSIONS.join(", "))]
    NoImages { dir: PathBuf },
    #[error(
        "{}: not a readable image: its first bytes are not those of a PNG, JPEG, BMP, TIFF or PNM image",
        .file.display()
    )]
    NotAnImage { file: PathBuf },
    #[error("{}: the {format} header is damaged: {message}", .file.display())]
    BadHeader {
        file: PathBuf,
        format: &'static str,
        message: String,
    },
    #[error("{}: the header says {} px{}", .file.display(), size_text(*.width, *.height), rule_text(.rule))]
    Size {
        file: PathBuf,
        width: u64,
        height: u64,
        rule: SizeRule,
    },
    #[error("{}: cannot be decoded (damaged or truncated){}", .file.display(), cause_text(.message))]
    Undecodable { file: PathBuf, message: String },
    #[error(
        "{}: the header says {} px but it decodes as {} px",
        .file.display(), size_text(.header.0, .header.1), size_text(.decoded.0, .decoded.1)
    )]
    Inconsistent {
        file: PathBuf,
        header: (u64, u64),
        decoded: (u64, u64),
    },
}

/// `1280x720`.
fn size_text(width: u64, height: u64) -> String {
    format!("{width}x{height}")
}

fn rule_text(rule: &SizeRule) -> String {
    match rule {
        SizeRule::Camera {
            width_px,
            height_px,
        } => format!(
            " but the camera is calibrated at {width_px}x{height_px} px ([camera] width_px, height_px)"
        ),
        SizeRule::AtMost {
            width_px,
            height_px,
        } => format!(", larger than the {width_px}x{height_px} px allowed"),
    }
}

fn cause_text(message: &str) -> String {
    if message.is_empty() {
        String::new()
    } else {
        format!(": {message}")
    }
}

/// A colour image as an 8-bit BGR matrix.
pub fn read_color(path: &Path, rule: SizeRule) -> Result<Mat, ImageError> {
    decode(path, rule, IMREAD_COLOR)
}

/// A grey image as an 8-bit matrix.
pub fn read_gray(path: &Path, rule: SizeRule) -> Result<Mat, ImageError> {
    decode(path, rule, IMREAD_GRAYSCALE)
}

fn decode(path: &Path, rule: SizeRule, flags: i32) -> Result<Mat, ImageError> {
    let bytes = read_bytes(path, IMAGE)?;
    let (width, height) = header_size(path, &bytes)?;
    rule.check(path, width, height)?;
    let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_ERROR);
    let undecodable = |message: String| ImageError::Undecodable {
        file: path.to_path_buf(),
        message,
    };
    let buffer = Vector::<u8>::from_slice(&bytes);
    let mat = super::quiet::quietly(|| imdecode(&buffer, flags | IMREAD_IGNORE_ORIENTATION))
        .map_err(|e| undecodable(first_line(&e.message)))?;
    if mat.empty() {
        return Err(undecodable(String::new()));
    }
    let decoded = (
        u64::try_from(mat.cols()).unwrap_or_default(),
        u64::try_from(mat.rows()).unwrap_or_default(),
    );
    if decoded != (width, height) {
        return Err(ImageError::Inconsistent {
            file: path.to_path_buf(),
            header: (width, height),
            decoded,
        });
    }
    Ok(mat)
}

/// OpenCV's messages can run over several lines; the first says what failed.
fn first_line(text: &str) -> String {
    text.lines().next().unwrap_or_default().trim().to_string()
}

/// Width and height from the header of one of the accepted formats.
fn header_size(path: &Path, bytes: &[u8]) -> Result<(u64, u64), ImageError> {
    use imagesize::ImageType;
    let format = match imagesize::image_type(bytes) {
        Ok(ImageType::Png) => "PNG",
        Ok(ImageType::Jpeg) => "JPEG",
        Ok(ImageType::Bmp) => "BMP",
        Ok(ImageType::Tiff) => "TIFF",
        Ok(ImageType::Pnm) => "PNM",
        _ => {
            return Err(ImageError::NotAnImage {
                file: path.to_path_buf(),
            });
        }
    };
    let size = imagesize::blob_size(bytes).map_err(|e| ImageError::BadHeader {
        file: path.to_path_buf(),
        format,
        message: e.to_string(),
    })?;
    // A BMP's height is signed: negative for the rows stored top-down (a common layout),
    // which the header reader gives as its 32-bit two's complement.
    let height = if format == "BMP" {
        u64::from((size.height as u32 as i32).unsigned_abs())
    } else {
        size.height as u64
    };
    Ok((size.width as u64, height))
}

/// The image files of `dir` (by their name's ending), sorted by name; a folder without any is
/// refused.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>, ImageError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| listing_error(dir, "a folder of images", e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| IMAGE_EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()))
        })
        .collect();
    if files.is_empty() {
        return Err(ImageError::NoImages {
            dir: dir.to_path_buf(),
        });
    }
    files.sort();
    Ok(files)
}
