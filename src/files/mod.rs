//! Every file the program opens or creates, through one guarded door.
//!
//! Reading ([`read_bytes`], [`read_text`], [`open_regular`]): only a regular file is read (a
//! FIFO would block, `/dev/zero` never ends), opened without blocking and checked again on the
//! open file, and at most the limit its use allows ([`Guard`]). A missing file, a folder, a
//! symbolic link that loops and a device each say so in one line.
//!
//! Creating ([`create_new`], [`create_dir_new`]): a new name only, never through a link
//! planted where the file is to go; rewriting an output ([`write_replacing`]): by rename.

mod create;
mod error;
mod kind;
mod read;

pub use create::{create_dir_new, create_new, write_replacing};
pub use error::{FileError, listing_error};
pub use kind::FileKind;
pub use read::{Guard, open_regular, read_bytes, read_text};
