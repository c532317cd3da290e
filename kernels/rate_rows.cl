// Cue sums of every (particle, view) from its outlines (fk_project), by the row algorithm of
// kernels/z_buffer_rows.h, which the host prepends to this file. One work-item rates one
// band of rows of one (particle, view): with a band as tall as the image (the CPU default)
// a work-item rates a whole view and needs no synchronisation; shorter bands give a GPU
// more work-items, and their sums meet through atomics.
#pragma OPENCL FP_CONTRACT OFF

#define OUTLINE_FLOATS 16

// outlines: numPV x 19 x OUTLINE_FLOATS (fk_project's layout; field 11 < 0: not drawn);
// cueBits: numViews x height x HT_CUE_ROW_WORDS words (Phi^a bits, Phi^e != 0 bits); edgeEnergy: numViews x
// height x width Phi^e squared; depth: numViews x height x width measured depths, read where
// the cue bits mark one; pairs: the numPairs (particle, view) indices pv = particle x
// numViews + view to rate; sums: numPV x HT_NUM_SUMS (area pixels, skin hits, edge pixels,
// energy, depth pixels, depth residual), zeroed by the host when bands share them.
__kernel void rate_rows(__global const float* outlines, __global const ulong* cueBits,
                        __global const ushort* edgeEnergy, __global const float* depth,
                        const int width, const int height, const int numViews,
                        __global const uint* pairs, const int numPairs, const float edgeGap,
                        const float depthCap, const int rowShift, const int bandRows,
                        __global uint* sums) {
  const int bands = (height + bandRows - 1) / bandRows;
  const int item = get_global_id(0);
  if (item >= numPairs * bands) return;
  const int pv = (int)pairs[item / bands], band = item % bands;
  const int view = pv % numViews;
  __global const float* o = outlines + (size_t)pv * HT_NUM_SEGMENTS * OUTLINE_FLOATS;
  HtShape shapes[HT_NUM_SEGMENTS];
  for (int i = 0; i < HT_NUM_SEGMENTS; ++i) {
    __global const float* g = o + i * OUTLINE_FLOATS;
    ht_make_shape(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8], g[9], g[10], g[11] > 0.f,
                  g[12], g[13], g[14], g[15], g[11] >= 0.f, height, &shapes[i]);
  }
  unsigned int s[HT_NUM_SUMS];
  ht_rate_rows(shapes, edgeGap, rowShift, width, height, band * bandRows, band * bandRows + bandRows,
               cueBits + (size_t)view * height * HT_CUE_ROW_WORDS,
               edgeEnergy + (size_t)view * height * width, depth + (size_t)view * height * width,
               depthCap, s);
  if (bands == 1) {
    for (int k = 0; k < HT_NUM_SUMS; ++k) sums[(size_t)pv * HT_NUM_SUMS + k] = s[k];
  } else {
    for (int k = 0; k < HT_NUM_SUMS; ++k)
      if (s[k] != 0u) atomic_add(&sums[(size_t)pv * HT_NUM_SUMS + k], s[k]);
  }
}
