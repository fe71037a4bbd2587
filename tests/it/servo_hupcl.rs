//! Clearing hang-up-on-close (`stty -hupcl`) on a serial port, checked on a pseudo-terminal:
//! with it cleared, closing the port no longer drops DTR, so the next open does not reset an
//! Uno (a one-shot `visarm arm` after the console).

use serialport::SerialPort;
use std::os::fd::AsRawFd;
use visarm::servo::SerialTransport;
use visarm::servo::serial::{clear_hupcl, hupcl_is_set};

#[test]
fn clear_hupcl_clears_the_flag_on_a_pty() {
    let (master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let fd = slave.as_raw_fd();
    // A fresh terminal hangs up on close by default; make sure, so the test can fail.
    {
        use nix::sys::termios::{ControlFlags, SetArg, tcgetattr, tcsetattr};
        let mut t = tcgetattr(fd).unwrap();
        t.control_flags.insert(ControlFlags::HUPCL);
        tcsetattr(fd, SetArg::TCSANOW, &t).unwrap();
    }
    assert!(hupcl_is_set(fd).unwrap());
    clear_hupcl(fd).unwrap();
    assert!(!hupcl_is_set(fd).unwrap(), "HUPCL still set");
    drop(master);
}

#[test]
fn the_transport_clears_it_on_the_port_it_opened() {
    let (master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("the slave's path");
    let transport = SerialTransport::open(&path, 115_200, 10).unwrap();
    {
        use nix::sys::termios::{ControlFlags, SetArg, tcgetattr, tcsetattr};
        let mut t = tcgetattr(slave.as_raw_fd()).unwrap();
        t.control_flags.insert(ControlFlags::HUPCL);
        tcsetattr(slave.as_raw_fd(), SetArg::TCSANOW, &t).unwrap();
    }
    assert!(hupcl_is_set(slave.as_raw_fd()).unwrap());
    transport.clear_hang_up_on_close().unwrap();
    // The flag belongs to the terminal, not to one descriptor: every open of it sees it.
    assert!(!hupcl_is_set(slave.as_raw_fd()).unwrap(), "HUPCL still set");
    drop(transport);
    drop(master);
}
