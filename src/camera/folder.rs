//! A folder of images as a frame source, in file-name order (replay and tests). Each call
//! returns the next image; after the last one the source is closed, or starts over when it
//! repeats (a still image or a recording as the console's camera). Every image is read through
//! the guarded reader, its header's size checked before it is decoded.

use super::image_file::{SizeRule, list_images};
use super::{CameraError, Frame, FrameSource, read_image};
use std::path::{Path, PathBuf};
use std::time::Duration;

pub struct FolderSource {
    files: Vec<PathBuf>,
    next: usize,
    /// Time between frames stamped on them, ms (the recording's frame period).
    period_ms: u64,
    repeat: bool,
    /// What size an image may have.
    size: SizeRule,
    /// Frames served so far (their sequence numbers go on when the folder starts over).
    served: u64,
}

impl FolderSource {
    /// The images of `dir`, of any size up to the largest frame the config allows; an error
    /// when it cannot be listed or holds none.
    pub fn open(dir: &Path, period_ms: u64) -> Result<Self, CameraError> {
        let files = list_images(dir).map_err(|e| CameraError::Device(e.to_string()))?;
        Ok(FolderSource {
            files,
            next: 0,
            period_ms,
            repeat: false,
            size: SizeRule::at_most_max(),
            served: 0,
        })
    }

    /// Only images of this size (the camera's, for the sort engine's eyes).
    pub fn sized(mut self, size: SizeRule) -> Self {
        self.size = size;
        self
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
        let mut frame =
            read_image(path, self.size).map_err(|e| CameraError::Device(e.to_string()))?;
        frame.seq = self.served;
        frame.timestamp_ms = self.served * self.period_ms;
        self.next += 1;
        self.served += 1;
        Ok(frame)
    }
}
