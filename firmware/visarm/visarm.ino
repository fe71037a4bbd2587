// Visarm firmware for an Arduino Uno driving six servos through a PCA9685.
//
// A superset of the original sketch's protocol (docs/firmware.md): SET and GET keep their exact
// replies and timing, so an unchanged host still works; HELLO, MOVE, STOP and LIMITS are new
// (docs/visarm-firmware.md). Angles are kept in tenths of a degree.
#include <Arduino.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <stdio.h>
#include <string.h>
#include "rig.h"
#include "motion.h"
#include "pca9685.h"

// The reset cause, saved before the C runtime clears memory: MCUSR itself, and r2, where newer
// optiboot bootloaders leave the MCUSR they read (and cleared) before starting the sketch.
extern "C" {
uint8_t visarm_mcusr __attribute__((section(".noinit")));
uint8_t visarm_r2 __attribute__((section(".noinit")));
void visarm_save_reset_cause(void) __attribute__((naked, used, section(".init3")));
void visarm_save_reset_cause(void) {
  uint8_t r2;
  __asm__ __volatile__("mov %0, r2" : "=r"(r2));
  visarm_r2 = r2;
  visarm_mcusr = MCUSR;
  MCUSR = 0;
  wdt_disable();  // a watchdog reset leaves the watchdog running
}
}

static const char *reset_cause() {
  uint8_t f = visarm_mcusr ? visarm_mcusr : visarm_r2;
  if (f & _BV(PORF)) return "power-on";
  if (f & _BV(WDRF)) return "watchdog";
  if (f & _BV(BORF)) return "brown-out";
  if (f & _BV(EXTRF)) return "external";
  return "unknown";
}

static int16_t pos[CHANNELS];    // what the PWM holds now, tenths of a degree
static bool pca_ok;              // the PCA9685 answered its last write
static bool moving;              // a MOVE is under way
static Move mv;
static uint32_t move_t0_ms;      // when the MOVE started (millis)
static uint32_t frame_index;     // frames of the MOVE written so far
static uint32_t last_line_ms;    // when the last line arrived (millis), for the dead-man
static char line[LINE_BYTES + 1];
static uint8_t line_len;

static void write_pwm() {
  uint16_t counts[CHANNELS];
  for (uint8_t ch = 0; ch < CHANNELS; ch++) counts[ch] = pulse_counts(pos[ch]);
  pca_ok = pca_write_all(counts);
}

static void print_tenths(int16_t t) {
  if (t < 0) {
    Serial.print('-');
    t = -t;
  }
  Serial.print(t / 10);
  Serial.print('.');
  Serial.print(t % 10);
}

static void print_angles(const __FlashStringHelper *word) {
  Serial.print(word);
  for (uint8_t ch = 0; ch < CHANNELS; ch++) {
    Serial.print(' ');
    print_tenths(pos[ch]);
  }
  Serial.print(F("\r\n"));
}

static void reply(const __FlashStringHelper *s) {
  Serial.print(s);
  Serial.print(F("\r\n"));
}

// Waits until `deadline` (micros), feeding the watchdog, asleep (idle: the timers and the
// serial ring run on) while more than a timer tick is left, then busy to the microsecond. Reads
// nothing (the original blocks). micros(), not millis(): millis() lags real time by up to a
// millisecond, which would make a SET shorter than the original's timing.
static void wait_until_us(uint32_t deadline) {
  for (;;) {
    wdt_reset();
    int32_t left = (int32_t)(deadline - micros());
    if (left <= 0) return;
    if (left > 1100) {
      set_sleep_mode(SLEEP_MODE_IDLE);
      sleep_mode();  // the 1.024 ms timer-0 tick wakes it at the latest
    }
  }
}

// The original SET: six integers like sscanf("%d"), clamped to +-90, channels moved one after
// another in 1-deg steps of SET_STEP_MS, blocking, then READY.
static void cmd_set(const char *args) {
  int a[CHANNELS];
  int n = sscanf(args, "%d %d %d %d %d %d", &a[0], &a[1], &a[2], &a[3], &a[4], &a[5]);
  Serial.print(F("COUNT="));
  Serial.print(n);
  Serial.print(F("\r\n"));
  if (n != CHANNELS) {
    reply(F("ERR BAD_FORMAT"));
    return;
  }
  uint32_t deadline = micros();
  for (uint8_t ch = 0; ch < CHANNELS; ch++) {
    int target = constrain(a[ch], -90, 90);
    int cur = pos[ch] >= 0 ? (pos[ch] + 5) / 10 : -((-pos[ch] + 5) / 10);
    int dir = target > cur ? 1 : -1;
    for (;;) {
      pos[ch] = cur * 10;
      write_pwm();
      deadline += SET_STEP_MS * 1000UL;
      wait_until_us(deadline);
      if (cur == target) break;
      cur += dir;
    }
  }
  reply(F("READY"));
}

// One number with at most one decimal, in tenths: "-12", "7.5". Advances `p`.
static bool parse_tenths(const char *&p, int32_t &out) {
  while (*p == ' ' || *p == '\t') p++;
  bool neg = false;
  if (*p == '-' || *p == '+') neg = *p++ == '-';
  if (*p < '0' || *p > '9') return false;
  int32_t v = 0;
  while (*p >= '0' && *p <= '9') {
    v = v * 10 + (*p++ - '0');
    if (v > 100000L) return false;
  }
  v *= 10;
  if (*p == '.') {
    p++;
    if (*p < '0' || *p > '9') return false;
    v += *p++ - '0';
  }
  if (*p != '\0' && *p != ' ' && *p != '\t') return false;
  out = neg ? -v : v;
  return true;
}

// MOVE <ms> a0 .. a5: all channels to the targets together, in no less than <ms> and within the
// channels' limits. Replies MOVING <planned ms> now and DONE <angles> on arrival.
static void cmd_move(const char *args) {
  if (moving) {
    reply(F("ERR BUSY"));
    return;
  }
  const char *p = args;
  int32_t ms10;
  int16_t to[CHANNELS];
  if (!parse_tenths(p, ms10) || ms10 < 0 || ms10 % 10 != 0) {
    reply(F("ERR BAD_FORMAT"));
    return;
  }
  uint32_t asked_ms = (uint32_t)(ms10 / 10);
  bool in_range = asked_ms <= MAX_MOVE_MS;
  for (uint8_t ch = 0; ch < CHANNELS; ch++) {
    int32_t t;
    if (!parse_tenths(p, t)) {
      reply(F("ERR BAD_FORMAT"));
      return;
    }
    if (t < -LIMIT_TENTHS || t > LIMIT_TENTHS) in_range = false;
    to[ch] = (int16_t)constrain(t, -LIMIT_TENTHS, LIMIT_TENTHS);
  }
  while (*p == ' ' || *p == '\t') p++;
  if (*p != '\0') {
    reply(F("ERR BAD_FORMAT"));
    return;
  }
  if (!in_range) {
    reply(F("ERR RANGE"));
    return;
  }
  plan_move(mv, pos, to, asked_ms);
  move_t0_ms = millis();
  frame_index = 0;
  moving = true;
  Serial.print(F("MOVING "));
  Serial.print(mv.duration_ms);
  Serial.print(F("\r\n"));
}

// Halts a MOVE where the interpolation is now and reports it with `word`.
static void halt(const __FlashStringHelper *word) {
  if (moving) {
    uint32_t t = millis() - move_t0_ms;
    for (uint8_t ch = 0; ch < CHANNELS; ch++) pos[ch] = move_at(mv, ch, t);
    write_pwm();
    moving = false;
  }
  print_angles(word);
}

static void cmd_hello() {
  Serial.print(F("HELLO visarm " VISARM_VERSION " proto="));
  Serial.print(VISARM_PROTO);
  Serial.print(pca_ok ? F(" pca9685=ok") : F(" pca9685=missing"));
  Serial.print(F(" reset="));
  Serial.print(reset_cause());
  Serial.print(F(" frame_ms="));
  Serial.print(FRAME_MS);
  Serial.print(F(" deadman_ms="));
  Serial.print(DEADMAN_MS);
  reply(F(" caps=MOVE,STOP,LIMITS,TENTHS,DEADMAN"));
}

static void print_list(const __FlashStringHelper *name, const uint16_t *v) {
  Serial.print(name);
  for (uint8_t ch = 0; ch < CHANNELS; ch++) {
    Serial.print(ch ? ',' : '=');
    Serial.print(v[ch]);
  }
}

static void cmd_limits() {
  Serial.print(F("LIMITS"));
  print_list(F(" speed_dps"), MAX_SPEED_DPS);
  print_list(F(" accel_dps2"), MAX_ACCEL_DPS2);
  Serial.print(F(" min="));
  print_tenths(-LIMIT_TENTHS);
  Serial.print(F(" max="));
  print_tenths(LIMIT_TENTHS);
  Serial.print(F("\r\n"));
}

// The word `w` and then the end of the line or a space.
static bool is_word(const char *s, const char *w) {
  size_t n = strlen(w);
  return strncmp(s, w, n) == 0 && (s[n] == '\0' || s[n] == ' ' || s[n] == '\t');
}

static void handle_line(char *s) {
  // trim (C isspace), then echo as the original does
  while (*s == ' ' || (*s >= '\t' && *s <= '\r')) s++;
  size_t n = strlen(s);
  while (n > 0 && (s[n - 1] == ' ' || (s[n - 1] >= '\t' && s[n - 1] <= '\r'))) s[--n] = '\0';
  Serial.print(F("RAW: '"));
  Serial.print(s);
  Serial.print(F("'\r\n"));
  // the original matches SET and GET by prefix, case-sensitive
  if (strncmp(s, "SET", 3) == 0) {
    if (moving) reply(F("ERR BUSY"));
    else cmd_set(s + 3);
  } else if (strncmp(s, "GET", 3) == 0) {
    print_angles(F("ANGLES"));
  } else if (is_word(s, "STOP")) {
    halt(F("STOPPED"));
  } else if (is_word(s, "MOVE")) {
    cmd_move(s + 4);
  } else if (is_word(s, "HELLO")) {
    cmd_hello();
  } else if (is_word(s, "LIMITS")) {
    cmd_limits();
  } else {
    reply(F("ERR UNKNOWN_CMD"));
  }
}

static void read_serial() {
  while (Serial.available() > 0) {
    char c = (char)Serial.read();
    if (c == '\n' || c == '\r') {
      if (line_len == 0) continue;  // empty lines are ignored (so \r\n is fine)
      line[line_len] = '\0';
      line_len = 0;
      last_line_ms = millis();
      handle_line(line);
    } else if (line_len < LINE_BYTES) {
      line[line_len++] = c;  // the rest of an overlong line is dropped
    }
  }
}

static void run_motion() {
  if (!moving) return;
  uint32_t now = millis();
  if (now - last_line_ms > DEADMAN_MS) {
    halt(F("DEADMAN"));
    return;
  }
  uint32_t t = (frame_index + 1) * FRAME_MS;
  if ((int32_t)(now - (move_t0_ms + t)) < 0) return;
  frame_index++;
  for (uint8_t ch = 0; ch < CHANNELS; ch++) pos[ch] = move_at(mv, ch, t);
  write_pwm();
  if (t >= mv.duration_ms) {
    moving = false;
    print_angles(F("DONE"));
  }
}

void setup() {
  Serial.begin(SERIAL_BAUD);
  pca_begin();
  for (uint8_t ch = 0; ch < CHANNELS; ch++) pos[ch] = 0;
  write_pwm();  // every channel jumps to 0 deg, as the original
  wait_until_us(micros() + BOOT_BANNER_MS * 1000UL);
  reply(F("READY"));
  wdt_enable(WDTO_1S);
}

void loop() {
  wdt_reset();
  read_serial();
  run_motion();
  // sleep until the next interrupt: the 1 ms timer tick, a received byte or a sent one
  set_sleep_mode(SLEEP_MODE_IDLE);
  sleep_mode();
}
