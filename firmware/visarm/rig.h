// The rig this firmware drives: an Arduino Uno (ATmega328P, 16 MHz) with a PCA9685 servo board
// and six hobby servos. The numbers are the same facts as docs/firmware.md (the original
// firmware's pulse widths and channel order) plus the motion limits this firmware enforces.
#pragma once
#include <stdint.h>

#define VISARM_VERSION "0.1.0"  // this firmware's version (HELLO reports it)
#define VISARM_PROTO 1          // protocol revision (HELLO reports it)

#define SERIAL_BAUD 115200UL    // the link, bit/s, 8N1, as the original

#define CHANNELS 6              // 0 base, 1 shoulder, 2 elbow, 3 wrist pitch, 4 wrist roll, 5 gripper

#define PCA9685_ADDR 0x40       // the PCA9685's 7-bit I2C address (A0..A5 low)
#define PCA9685_OSC_HZ 25000000UL // its internal oscillator, Hz
#define PWM_HZ 50               // servo frame rate, Hz (one frame 20 ms)
#define I2C_HZ 400000UL         // I2C clock, Hz (the PCA9685 allows Fast-mode)

// Pulse count (of 4096 per 20 ms) = round(PULSE_MIN + PULSE_SPAN * (angle + 90) / 180), as the
// original: 102 / 307 / 512 counts at -90 / 0 / +90 deg.
#define PULSE_MIN 102           // counts at -90 deg
#define PULSE_SPAN 410          // counts from -90 to +90 deg

#define LIMIT_TENTHS 900        // servo range, tenths of a degree (+-90 deg, as the original)

#define FRAME_MS 20             // one servo frame, ms: the interpolator writes the PWM every frame
#define DEADMAN_MS 300          // a MOVE stops when no line arrives for this long, ms
#define LINE_BYTES 96           // longest line kept; the rest of a longer line is dropped, bytes
#define SET_STEP_MS 49          // legacy SET: one 1-deg step per channel, ms (the original's timing)
#define BOOT_BANNER_MS 1300     // sketch start (all channels at 0) to the READY banner, ms (as the original)
#define MAX_MOVE_MS 60000UL     // longest duration a MOVE may ask for, ms

// Per-channel motion limits a MOVE never exceeds, whatever the host asks for.
// Speed, deg/s: slower than the servos' no-load speed (about 300 deg/s, [sim.arm] in the config).
static const uint16_t MAX_SPEED_DPS[CHANNELS] = {120, 90, 90, 150, 180, 180};
// Acceleration, deg/s^2.
static const uint16_t MAX_ACCEL_DPS2[CHANNELS] = {360, 240, 240, 480, 600, 600};
