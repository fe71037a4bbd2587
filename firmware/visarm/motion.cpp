#include "motion.h"
#include <math.h>

// Normalised trapezoid: s(0) = 0, s(1) = 1, accelerating over [0, f], cruising, decelerating
// over [1 - f, 1]. Peak ds/dtau = 1 / (1 - f), peak d2s/dtau2 = 1 / (f (1 - f)).
static float profile(float tau, float f) {
  if (tau <= 0.0f) return 0.0f;
  if (tau >= 1.0f) return 1.0f;
  float k = 1.0f / (2.0f * f * (1.0f - f));
  if (tau < f) return tau * tau * k;
  if (tau > 1.0f - f) {
    float r = 1.0f - tau;
    return 1.0f - r * r * k;
  }
  return (tau - 0.5f * f) / (1.0f - f);
}

static float distance_deg(const int16_t from[CHANNELS], const int16_t to[CHANNELS], uint8_t ch) {
  int16_t d = to[ch] - from[ch];
  return (d < 0 ? -d : d) / 10.0f;
}

// The accelerating share that suits every channel for a duration of `t` s, or a negative value
// when none does (the duration is too short).
static float feasible_frac(const int16_t from[CHANNELS], const int16_t to[CHANNELS], float t) {
  float lo = 0.0f;
  float hi = 0.5f;
  for (uint8_t ch = 0; ch < CHANNELS; ch++) {
    float d = distance_deg(from, to, ch);
    if (d == 0.0f) continue;
    // speed: d / (t (1 - f)) <= v
    float f_speed = 1.0f - d / (t * MAX_SPEED_DPS[ch]);
    if (f_speed < hi) hi = f_speed;
    // acceleration: d / (t^2 f (1 - f)) <= a, so f (1 - f) >= c
    float c = d / (t * t * MAX_ACCEL_DPS2[ch]);
    if (c > 0.25f) return -1.0f;
    float f_accel = 0.5f * (1.0f - sqrtf(1.0f - 4.0f * c));
    if (f_accel > lo) lo = f_accel;
  }
  if (lo > hi) return -1.0f;
  return hi;  // the longest acceleration phase allowed: the gentlest on the gears
}

void plan_move(Move &m, const int16_t from[CHANNELS], const int16_t to[CHANNELS], uint32_t asked_ms) {
  float t = asked_ms / 1000.0f;
  for (uint8_t ch = 0; ch < CHANNELS; ch++) {
    m.from[ch] = from[ch];
    m.to[ch] = to[ch];
    float d = distance_deg(from, to, ch);
    float v = MAX_SPEED_DPS[ch];
    float a = MAX_ACCEL_DPS2[ch];
    // the channel's own fastest time: trapezoid d / v + v / a, or triangle 2 sqrt(d / a)
    float own = d >= v * v / a ? d / v + v / a : 2.0f * sqrtf(d / a);
    if (own > t) t = own;
  }
  uint32_t frames = (uint32_t)ceilf(t * 1000.0f / FRAME_MS - 1e-3f);
  float f = -1.0f;
  for (;;) {
    if (frames < 1) frames = 1;
    f = feasible_frac(from, to, frames * (FRAME_MS / 1000.0f));
    if (f > 0.0f) break;
    frames += 1 + frames / 32;
  }
  m.duration_ms = frames * FRAME_MS;
  m.accel_frac = f;
}

int16_t move_at(const Move &m, uint8_t ch, uint32_t t_ms) {
  if (t_ms >= m.duration_ms) return m.to[ch];
  float s = profile((float)t_ms / (float)m.duration_ms, m.accel_frac);
  float p = m.from[ch] + (m.to[ch] - m.from[ch]) * s;
  return (int16_t)lroundf(p);
}

uint16_t pulse_counts(int16_t tenths) {
  // PULSE_MIN + PULSE_SPAN * (tenths + 900) / 1800, rounded half up
  uint32_t num = (uint32_t)PULSE_SPAN * (uint32_t)(tenths + LIMIT_TENTHS);
  return PULSE_MIN + (uint16_t)((num + 900UL) / 1800UL);
}
