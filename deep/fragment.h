// A fragment: what one ray saw at one surface or volume piece, before
// clustering. The renderer produces fragments; deep/cluster.h turns a pixel's
// fragments into masked deep samples. No renderer types here.
#pragma once

#include <cstdint>

#include "deep/flags.h"

namespace deepref::deep {

struct Fragment {
  uint8_t cell = 0;       ///< subpixel bit index 0..63, SubpixelMask bit order (sy from the bottom)
  uint8_t ray = 0;        ///< ray index inside the cell, 0..raysPerCell-1
  uint16_t hit = 0;       ///< order of this hit along its ray (0 = nearest)
  float z = 0.0f;         ///< camera depth (distance along the view axis)
  float zBack = 0.0f;     ///< back depth: > z for a volume piece, = z for a surface hit
  float r = 0.0f, g = 0.0f, b = 0.0f, a = 0.0f;  ///< premultiplied colour and alpha of this hit alone
  float nx = 0.0f, ny = 0.0f, nz = 0.0f;         ///< unit shading normal (any fixed space), 0 for volumes
  uint32_t objectId = 0;  ///< which object (instance) was hit
  uint32_t primId = 0;    ///< which primitive (triangle, micropolygon) was hit
  SampleFlags flags;      ///< hard surface, matte; 0 for volume pieces
};

}  // namespace deepref::deep
