// The PCA9685 16-channel PWM chip, a few registers over Wire (no third-party library).
#pragma once
#include <stdint.h>
#include "rig.h"

// Probes the chip and sets it up for PWM_HZ servo frames. False when nothing answers at
// PCA9685_ADDR (the firmware then runs on and says so in its HELLO reply).
bool pca_begin();

// Writes the pulses of channels 0..CHANNELS-1 (counts of 4096) in one auto-increment burst, so
// that the chip updates them together (on the I2C stop). False when the chip did not answer.
bool pca_write_all(const uint16_t counts[CHANNELS]);
