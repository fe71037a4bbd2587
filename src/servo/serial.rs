//! The serial link to a real Uno (or the simulated device's pty): 115200 8N1, no flow control,
//! with the wall clock. Reads wait at most until the request's deadline.

use super::transport::{LinkOp, Transport, TransportError};
use serialport::{DataBits, FlowControl, Parity, SerialPort, StopBits, TTYPort};
use std::io::{ErrorKind, Read, Write};
use std::os::fd::{AsRawFd, RawFd};
use std::time::{Duration, Instant};

/// Clears a terminal's hang-up-on-close flag (`HUPCL`, what `stty -hupcl` does): the last
/// close then leaves DTR up, so the next open of an Uno's port does not reset the board.
pub fn clear_hupcl(fd: RawFd) -> std::io::Result<()> {
    use nix::sys::termios::{ControlFlags, SetArg, tcgetattr, tcsetattr};
    let mut termios = tcgetattr(fd).map_err(std::io::Error::from)?;
    termios.control_flags.remove(ControlFlags::HUPCL);
    tcsetattr(fd, SetArg::TCSANOW, &termios).map_err(std::io::Error::from)
}

/// Whether a terminal's `HUPCL` flag is set.
pub fn hupcl_is_set(fd: RawFd) -> std::io::Result<bool> {
    use nix::sys::termios::{ControlFlags, tcgetattr};
    let termios = tcgetattr(fd).map_err(std::io::Error::from)?;
    Ok(termios.control_flags.contains(ControlFlags::HUPCL))
}

pub struct SerialTransport {
    path: String,
    baud: u32,
    reopen_pause_ms: u64,
    port: Option<TTYPort>,
    epoch: Instant,
}

impl SerialTransport {
    /// Opens the port. On an Uno this resets the board: connect waits for its banner.
    pub fn open(path: &str, baud: u32, reopen_pause_ms: u64) -> Result<Self, TransportError> {
        let mut t = SerialTransport {
            path: path.to_string(),
            baud,
            reopen_pause_ms,
            port: None,
            epoch: Instant::now(),
        };
        t.port = Some(t.open_port()?);
        Ok(t)
    }

    pub fn from_config(path: &str, serial: &crate::config::Serial) -> Result<Self, TransportError> {
        SerialTransport::open(path, serial.baud, serial.reopen_pause_ms)
    }

    fn open_port(&self) -> Result<TTYPort, TransportError> {
        serialport::new(&self.path, self.baud)
            .data_bits(DataBits::Eight)
            .parity(Parity::None)
            .stop_bits(StopBits::One)
            .flow_control(FlowControl::None)
            .timeout(Duration::from_millis(10))
            .open_native()
            .map_err(|e| TransportError::io(LinkOp::Open, &self.path, e.into()))
    }

    /// Clears `HUPCL` on the open port (see [`clear_hupcl`]).
    pub fn clear_hang_up_on_close(&self) -> Result<(), TransportError> {
        let port = self.port.as_ref().ok_or_else(|| TransportError::Closed {
            port: self.path.clone(),
        })?;
        clear_hupcl(port.as_raw_fd())
            .map_err(|e| TransportError::io(LinkOp::Configure, &self.path, e))
    }

    fn port(&mut self) -> Result<&mut TTYPort, TransportError> {
        let port = self.path.clone();
        self.port.as_mut().ok_or(TransportError::Closed { port })
    }
}

impl Transport for SerialTransport {
    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        let path = self.path.clone();
        let port = self.port()?;
        port.write_all(bytes)
            .and_then(|_| port.flush())
            .map_err(|e| TransportError::io(LinkOp::Write, &path, e))
    }

    fn read(&mut self, deadline_ms: u64) -> Result<Vec<u8>, TransportError> {
        let path = self.path.clone();
        let now = self.now_ms();
        if now >= deadline_ms {
            return Ok(Vec::new());
        }
        let port = self.port()?;
        port.set_timeout(Duration::from_millis(deadline_ms - now))
            .map_err(|e| TransportError::io(LinkOp::Configure, &path, e.into()))?;
        let mut buf = [0u8; 256];
        match port.read(&mut buf) {
            Ok(n) => Ok(buf.get(..n).unwrap_or_default().to_vec()),
            Err(e) if e.kind() == ErrorKind::TimedOut || e.kind() == ErrorKind::Interrupted => {
                Ok(Vec::new())
            }
            Err(e) => Err(TransportError::io(LinkOp::Read, &path, e)),
        }
    }

    fn now_ms(&mut self) -> u64 {
        u64::try_from(self.epoch.elapsed().as_millis()).unwrap_or(u64::MAX)
    }

    /// Flushes the operating system's input queue: a `READY` left there from before this open
    /// must not pass for the boot banner.
    fn discard_input(&mut self) -> Result<(), TransportError> {
        let path = self.path.clone();
        self.port()?
            .clear(serialport::ClearBuffer::Input)
            .map_err(|e| TransportError::io(LinkOp::Configure, &path, e.into()))
    }

    fn reopen(&mut self) -> Result<(), TransportError> {
        self.port = None;
        std::thread::sleep(Duration::from_millis(self.reopen_pause_ms));
        self.port = Some(self.open_port()?);
        Ok(())
    }

    fn name(&self) -> String {
        self.path.clone()
    }
}
