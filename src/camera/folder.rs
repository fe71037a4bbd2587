//! A folder of images as a frame source, in file-name order (replay and tests). Each call
//! returns the next image; after the last one the source is closed, or starts over when it
//! repeats (a still image or a recording as the console's camera).

use super::{CameraError, Frame, FrameSource, read_image};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// File name endings taken as images.
const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "bmp", "tif", "tiff"];

pub struct FolderSource {
    files: Vec<PathBuf>,
    next: usize,
    /// Time between frames stamped on them, ms (the recording's frame period).
    period_ms: u64,
    repeat: bool,
    /// Frames served so far (their sequence numbers go on when the folder starts over).
    served: u64,
}

impl FolderSource {
    /// The images of `dir`; an error when it cannot be listed or holds none.
    pub fn open(dir: &Path, period_ms: u64) -> Result<Self, CameraError> {
        let entries = std::fs::read_dir(dir).map_err(|e| {
            CameraError::Device(format!("{}: cannot list the folder: {e}", dir.display()))
        })?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|x| x.to_str())
                    .is_some_and(|x| IMAGE_EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()))
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(CameraError::Device(format!(
                "{}: no images in the folder",
                dir.display()
            )));
        }
        Ok(FolderSource {
            files,
            next: 0,
            period_ms,
            repeat: false,
            served: 0,
        })
    }

    /// After the last image, start over instead of closing.
    pub fn repeating(mut self) -> Self {
        self.repeat = true;
        self
    }

    pub fn len(&self) -> usize {
        self.files.len()
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
}

impl FrameSource for FolderSource {
    fn next_frame(&mut self, _timeout: Duration) -> Result<Frame, CameraError> {
        if self.repeat && self.next >= self.files.len() {
            self.next = 0;
        }
        let Some(path) = self.files.get(self.next) else {
            return Err(CameraError::Closed);
        };
        let mut frame = read_image(path)?;
        frame.seq = self.served;
        frame.timestamp_ms = self.served * self.period_ms;
        self.next += 1;
        self.served += 1;
        Ok(frame)
    }
}
