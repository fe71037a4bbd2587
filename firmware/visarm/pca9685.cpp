#include "pca9685.h"
#include <Arduino.h>
#include <Wire.h>

// Registers (PCA9685 datasheet, section 7.3).
static const uint8_t REG_MODE1 = 0x00;
static const uint8_t REG_MODE2 = 0x01;
static const uint8_t REG_LED0_ON_L = 0x06;  // LEDn_ON_L at 0x06 + 4 n, then ON_H, OFF_L, OFF_H
static const uint8_t REG_PRE_SCALE = 0xFE;
static const uint8_t MODE1_RESTART = 0x80;
static const uint8_t MODE1_AI = 0x20;        // register auto-increment
static const uint8_t MODE1_SLEEP = 0x10;     // oscillator off (PRE_SCALE is writable only then)
static const uint8_t MODE1_ALLCALL = 0x01;
static const uint8_t MODE2_OUTDRV = 0x04;    // totem-pole outputs; OCH = 0: outputs change on STOP

static bool write_reg(uint8_t reg, uint8_t value) {
  Wire.beginTransmission(PCA9685_ADDR);
  Wire.write(reg);
  Wire.write(value);
  return Wire.endTransmission() == 0;
}

bool pca_begin() {
  Wire.begin();
  Wire.setClock(I2C_HZ);
  Wire.setWireTimeout(3000, true);  // a stuck bus gives up after 3 ms instead of hanging
  Wire.beginTransmission(PCA9685_ADDR);
  if (Wire.endTransmission() != 0) return false;
  // prescale = round(osc / (4096 * rate)) - 1: 121 for 50 Hz at 25 MHz
  uint8_t prescale = (uint8_t)((PCA9685_OSC_HZ + 2048UL * PWM_HZ) / (4096UL * PWM_HZ) - 1);
  bool ok = write_reg(REG_MODE1, MODE1_SLEEP | MODE1_ALLCALL);
  ok = ok && write_reg(REG_PRE_SCALE, prescale);
  ok = ok && write_reg(REG_MODE2, MODE2_OUTDRV);
  ok = ok && write_reg(REG_MODE1, MODE1_AI | MODE1_ALLCALL);
  delayMicroseconds(500);  // the oscillator needs 500 us after waking
  ok = ok && write_reg(REG_MODE1, MODE1_RESTART | MODE1_AI | MODE1_ALLCALL);
  return ok;
}

bool pca_write_all(const uint16_t counts[CHANNELS]) {
  Wire.beginTransmission(PCA9685_ADDR);
  Wire.write(REG_LED0_ON_L);
  for (uint8_t ch = 0; ch < CHANNELS; ch++) {
    Wire.write(0);                          // ON at count 0
    Wire.write(0);
    Wire.write(counts[ch] & 0xFF);          // OFF at the pulse width
    Wire.write((counts[ch] >> 8) & 0x0F);
  }
  return Wire.endTransmission() == 0;
}
