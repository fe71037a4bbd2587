// Timed all-joint moves: one normalised trapezoidal profile shared by every channel, so that all
// channels leave and arrive together, stretched until no channel exceeds its speed or
// acceleration limit. Pure arithmetic, no hardware.
#pragma once
#include <stdint.h>
#include "rig.h"

struct Move {
  int16_t from[CHANNELS];  // start, tenths of a degree
  int16_t to[CHANNELS];    // end, tenths of a degree
  uint32_t duration_ms;    // planned duration, a whole number of frames
  float accel_frac;        // share of the duration spent accelerating (and decelerating), 0..0.5
};

// Plans a move from `from` to `to` taking at least `asked_ms`: the duration grows (to a whole
// number of FRAME_MS) until every channel keeps to MAX_SPEED_DPS and MAX_ACCEL_DPS2.
void plan_move(Move &m, const int16_t from[CHANNELS], const int16_t to[CHANNELS], uint32_t asked_ms);

// The position of channel `ch` at `t_ms` after the start, tenths of a degree (the end from
// `duration_ms` on).
int16_t move_at(const Move &m, uint8_t ch, uint32_t t_ms);

// Pulse count of 4096 for an angle in tenths of a degree (rounded, as the original).
uint16_t pulse_counts(int16_t tenths);
