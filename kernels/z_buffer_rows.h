// The z-buffer of paper IV.C, one image row at a time. This file is plain C that is also
// OpenCL C and C++: the OpenCL kernel (kernels/rate_rows.cl), the C++ row rater
// (host/rating/row_masks.cpp) and the per-pixel reference (host/rating/z_buffer.cpp) all compile it, so
// coverage, draw order and edges are defined once, with the same float operations.
//
// The model as the paper draws it: every segment's outline is the convex hull of its two end
// circles; segments are sorted by the depth of their centre and drawn far to near, nearer
// ones overwriting farther ones (the painter's rule of IV.C). A drawn pixel is an edge when a
// 4-neighbour inside the image is undrawn, or is drawn by a segment that is not its
// kinematic neighbour and lies more than the depth gap nearer or farther (an occluding
// contour); joints draw no edge.
//
// Rows may be rated on a lattice: every step-th image row (step = 1 << shift, rows with
// y % step == 0), whose vertical neighbours are then the lattice rows step above and below.
// With step 1 that is every pixel and its 4-neighbours; larger steps trade evidence for time.
//
// A row is kept as bit masks, 64 pixels a word: the pixels each segment shows there and the
// pixels drawn at all. Silhouettes, contours and cue sums are then word operations and
// population counts instead of a visit to every pixel.

#ifdef __OPENCL_VERSION__
// No fused multiply-adds: the host compiler rounds every operation, so must the device.
#pragma OPENCL FP_CONTRACT OFF
#define HT_GLOBAL __global
#define HT_SQRT(x) sqrt(x)
#define HT_FABS(x) fabs(x)
typedef ulong HtBits;
#define HT_POPCOUNT(x) ((unsigned int)popcount(x))
#define HT_CTZ(x) (63 - (int)clz((x) & (0 - (x))))
#else
#define HT_GLOBAL
#define HT_SQRT(x) std::sqrt(x)
#define HT_FABS(x) std::fabs(x)
typedef std::uint64_t HtBits;
#define HT_POPCOUNT(x) static_cast<unsigned int>(__builtin_popcountll(x))
#define HT_CTZ(x) __builtin_ctzll(x)
#endif

// Small helpers are inlined whatever the compiler's estimate: a call per row or span costs
// more than the work.
#define HT_INLINE static inline __attribute__((always_inline))

#define HT_NUM_SEGMENTS 19
#define HT_NONE 255
// Words of a row of skin bits in the cue buffers: rows of up to 1024 pixels. A cue row holds
// the skin bits, then as many words of bits marking where Phi^e is not zero, then as many
// marking where the stereo depth of the skin was measured (the depth cue).
#define HT_SKIN_WORDS 16
#define HT_CUE_ROW_WORDS (3 * HT_SKIN_WORDS)
// Cue sums of one (particle, view): area pixels, skin hits, edge pixels, edge energy, depth
// pixels, depth residual (0.1 mm).
#define HT_NUM_SUMS 6
// Words a row mask holds: a device that knows its images are narrower may define fewer
// (less private memory). At most HT_SKIN_WORDS.
#ifndef HT_MAX_WORDS
#define HT_MAX_WORDS 16
#endif
// (segment, row) spans one work-item keeps; beyond, they are cut row by row. A device rating
// short bands of rows may define a smaller table (less private memory).
#ifndef HT_MAX_SPANS
#define HT_MAX_SPANS 1024
#endif

// One segment's outline in one view, ready to be cut by rows.
typedef struct {
  float ax, ay, ra, bx, by, rb;  // end circles, pixels
  float l0x, l0y, l0s, l0y1;     // tangent line 0: upper end (x, y), dx/dy, lower end's y
  float l1x, l1y, l1s, l1y1;     // tangent line 1
  float xlo, xhi;                // columns it may cover (pixels)
  float zc;                      // mm: depth of the axis midpoint, the painter's sort key
  float ex, ey, len;             // unit axis a -> b and its length (pixels), for surface depth
  float za, zb, ma, mb;          // mm: axis depth and radius at a and b
  int hasLines;                  // 0: one circle contains the other; the outline is circle a
  int y0, y1;                    // image rows it may cover, inclusive (y0 > y1: none)
} HtShape;

// One image row: which segments with contour partners show there (seg, in near-to-far
// order), their spans (l, r) and the pixels each shows (vis, valid over the words of its
// span), and all drawn pixels (cover, over the words the view's model can reach).
typedef struct {
  int n;
  int seg[HT_NUM_SEGMENTS], l[HT_NUM_SEGMENTS], r[HT_NUM_SEGMENTS];
  int at[HT_NUM_SEGMENTS];  // segment i's index j, where present
  unsigned int present;     // bit i: segment i shows in this row
  HtBits vis[HT_NUM_SEGMENTS][HT_MAX_WORDS];
  HtBits cover[HT_MAX_WORDS];
  HtBits contour[HT_MAX_WORDS];  // pixels next to a contour partner's (over [w0, w1])
  // Undrawn pixels inside the image, words w0 - 1 .. w1 + 1 at index w + 1 (all zero for a
  // row outside the image): whatever borders them is silhouette.
  HtBits open[HT_MAX_WORDS + 2];
} HtRow;

HT_INLINE float ht_minf(float a, float b) { return a < b ? a : b; }
HT_INLINE float ht_maxf(float a, float b) { return a > b ? a : b; }
HT_INLINE float ht_clampf(float v, float lo, float hi) { return ht_minf(ht_maxf(v, lo), hi); }
// floor and ceil of a value well inside the int range, without a library call.
HT_INLINE int ht_floori(float v) {
  const int t = (int)v;
  return (float)t > v ? t - 1 : t;
}
HT_INLINE int ht_ceili(float v) {
  const int t = (int)v;
  return (float)t < v ? t + 1 : t;
}

// One tangent line from circle a to circle b along the outward normal (mx, my).
static void ht_tangent(float ax, float ay, float ra, float bx, float by, float rb, float mx,
                       float my, float* x, float* y, float* slope, float* yEnd) {
  float px = ax + ra * mx, py = ay + ra * my;
  float qx = bx + rb * mx, qy = by + rb * my;
  if (py > qy) {
    const float tx = px, ty = py;
    px = qx; py = qy; qx = tx; qy = ty;
  }
  const float dy = qy - py;
  *x = px;
  *y = py;
  if (dy > 1e-6f) {
    *slope = (qx - px) / dy;
    *yEnd = qy;
  } else {  // horizontal: the circles alone give that row's extent
    *slope = 0.f;
    *yEnd = py - 1.f;
  }
}

// From a projected round cone (the fields of RoundCone2D: circles, unit axis, length,
// side-line angle, degenerate), its axis end depths and radii (mm). Not drawn: no rows.
static void ht_make_shape(float ax, float ay, float ra, float bx, float by, float rb, float ex,
                          float ey, float len, float sinA, float cosA, int degenerate, float za,
                          float zb, float ma, float mb, int drawn, int height, HtShape* s) {
  s->ax = ax; s->ay = ay; s->ra = ra; s->bx = bx; s->by = by; s->rb = rb;
  s->zc = 0.5f * (za + zb);
  s->ex = ex; s->ey = ey; s->len = len;
  s->za = za; s->zb = zb; s->ma = ma; s->mb = mb;
  s->hasLines = degenerate ? 0 : 1;
  float top = ay - ra, bottom = ay + ra;
  s->xlo = ax - ra;
  s->xhi = ax + ra;
  s->l0x = s->l0y = s->l0s = s->l1x = s->l1y = s->l1s = 0.f;
  s->l0y1 = s->l1y1 = -1.f;
  if (s->hasLines) {
    top = ht_minf(top, by - rb);
    bottom = ht_maxf(bottom, by + rb);
    s->xlo = ht_minf(s->xlo, bx - rb);
    s->xhi = ht_maxf(s->xhi, bx + rb);
    // Outward normals of the two side lines: sinA along the axis, cosA across it.
    const float nx = -ey, ny = ex;
    ht_tangent(ax, ay, ra, bx, by, rb, sinA * ex + cosA * nx, sinA * ey + cosA * ny, &s->l0x,
               &s->l0y, &s->l0s, &s->l0y1);
    ht_tangent(ax, ay, ra, bx, by, rb, sinA * ex - cosA * nx, sinA * ey - cosA * ny, &s->l1x,
               &s->l1y, &s->l1s, &s->l1y1);
  }
  if (!s->hasLines) {  // circle b repeats circle a, so spans need no case for it
    s->bx = ax;
    s->by = ay;
    s->rb = ra;
    // Seen end-on: the surface is the nearer end's.
    if (zb - mb < za - ma) {
      s->za = zb;
      s->ma = mb;
    }
    s->zb = s->za;
    s->mb = s->ma;
  }
  const float limit = (float)height;
  s->y0 = ht_ceili(ht_clampf(top, -1.f, limit));
  s->y1 = ht_floori(ht_clampf(bottom, -1.f, limit));
  if (s->y0 < 0) s->y0 = 0;
  if (s->y1 > height - 1) s->y1 = height - 1;
  if (!drawn) {
    s->y0 = 1;
    s->y1 = 0;
  }
}

// The pixels [*l, *r] of row y inside the outline, clipped to the image; 0 if none. The
// outline's row interval is spanned by its circles' chords and its tangent lines' crossings.
// A row that crosses both tangent lines meets the (convex) outline there and nowhere else,
// so the circles need not be looked at; otherwise all four pieces are, without branches on
// the geometry: rows cross circles and lines unpredictably.
HT_INLINE int ht_row_span(const HtShape* s, int y, int width, int* l, int* r) {
  const float fy = (float)y, none = 3.0e38f;
  const int on0 = (fy >= s->l0y) & (fy <= s->l0y1), on1 = (fy >= s->l1y) & (fy <= s->l1y1);
  const float x0 = s->l0x + (fy - s->l0y) * s->l0s, x1 = s->l1x + (fy - s->l1y) * s->l1s;
  float lo = ht_minf(x0, x1), hi = ht_maxf(x0, x1);
  if (!(on0 & on1)) {
    const float da = fy - s->ay, qa = s->ra * s->ra - da * da;
    const float ha = HT_SQRT(ht_maxf(qa, 0.f));
    lo = qa >= 0.f ? s->ax - ha : none;
    hi = qa >= 0.f ? s->ax + ha : -none;
    // Circle b and the tangent lines; a degenerate outline repeats circle a and has no lines.
    const float db = fy - s->by, qb = s->rb * s->rb - db * db;
    const float hb = HT_SQRT(ht_maxf(qb, 0.f));
    lo = ht_minf(lo, qb >= 0.f ? s->bx - hb : none);
    hi = ht_maxf(hi, qb >= 0.f ? s->bx + hb : -none);
    lo = ht_minf(lo, on0 ? x0 : none);
    hi = ht_maxf(hi, on0 ? x0 : -none);
    lo = ht_minf(lo, on1 ? x1 : none);
    hi = ht_maxf(hi, on1 ? x1 : -none);
  }
  const float limit = (float)width;
  const int a = ht_ceili(ht_clampf(lo, -1.f, limit)), b = ht_floori(ht_clampf(hi, -1.f, limit));
  const int cl = a < 0 ? 0 : a, cr = b > width - 1 ? width - 1 : b;
  *l = cl;
  *r = cr;
  return (lo <= hi) & (cl <= cr);
}

// The depth cue at pixel (x, y), drawn by segment s: |measured - the model's surface depth
// there|, capped at `cap` mm, in 0.1 mm. The surface is the round cone's front: the depth of
// the axis point nearest the pixel (along the projected axis) less the radius there, the
// radius falling off as a sphere's toward the outline.
HT_INLINE unsigned int ht_depth_residual(const HtShape* s, int x, int y, float measured, float cap) {
  const float px = (float)x, py = (float)y;
  float t = 0.f;
  if (s->hasLines && s->len > 0.f) t = ht_clampf(((px - s->ax) * s->ex + (py - s->ay) * s->ey) / s->len, 0.f, 1.f);
  const float cx = s->ax + t * (s->bx - s->ax), cy = s->ay + t * (s->by - s->ay);
  const float rp = s->ra + t * (s->rb - s->ra);
  const float dx = cx - px, dy = cy - py;
  const float q = rp > 0.f ? ht_minf((dx * dx + dy * dy) / (rp * rp), 1.f) : 1.f;
  const float z = s->za + t * (s->zb - s->za) - (s->ma + t * (s->mb - s->ma)) * HT_SQRT(1.f - q);
  return (unsigned int)(10.f * ht_minf(HT_FABS(measured - z), cap));
}

// The segments that cover any row, farthest first (equal depths: lower index first, so
// drawn under). Returns how many.
static int ht_draw_order(const HtShape* s, int* order) {
  int n = 0;
  for (int i = 0; i < HT_NUM_SEGMENTS; ++i) {
    if (s[i].y0 > s[i].y1) continue;
    int k = n++;
    while (k > 0 && s[order[k - 1]].zc < s[i].zc) {
      order[k] = order[k - 1];
      --k;
    }
    order[k] = i;
  }
  return n;
}

// The segments joined to segment i by a joint, itself included, as a bit mask (HandModel
// order: 4 palm cones, 3 thumb segments, 3 per finger outward from the palm). Where joined
// segments meet is no contour; the palm cones all count as one body.
static unsigned int ht_joined(int i) {
  const unsigned int palm = 0xFu, attached = (1u << 4) | (1u << 7) | (1u << 10) | (1u << 13) | (1u << 16);
  if (i < 4) return palm | attached;
  const int first = i < 7 ? 4 : 7 + 3 * ((i - 7) / 3);  // the chain's segment at the palm
  unsigned int m = (1u << i) | (i > first ? 1u << (i - 1) : palm) ;
  if (i < first + 2) m |= 1u << (i + 1);
  return m;
}

// Squared distance from point p to segment ab (a == b allowed).
HT_INLINE float ht_point_segment2(float px, float py, float ax, float ay, float bx, float by) {
  const float ex = bx - ax, ey = by - ay, len2 = ex * ex + ey * ey;
  float t = len2 > 0.f ? ((px - ax) * ex + (py - ay) * ey) / len2 : 0.f;
  t = ht_clampf(t, 0.f, 1.f);
  const float dx = ax + t * ex - px, dy = ay + t * ey - py;
  return dx * dx + dy * dy;
}

// Could outlines i and j hold 4-neighbouring pixels? Each lies within its axis plus its
// larger radius, so not if the axes are more than both radii and 2 px apart (a margin
// that makes float rounding harmless: the test only ever keeps a pair it need not).
static int ht_may_touch(const HtShape* a, const HtShape* b) {
  const float reach = ht_maxf(a->ra, a->rb) + ht_maxf(b->ra, b->rb) + 2.f;
  const float ux = a->bx - a->ax, uy = a->by - a->ay, vx = b->bx - b->ax, vy = b->by - b->ay;
  const float o1 = ux * (b->ay - a->ay) - uy * (b->ax - a->ax), o2 = ux * (b->by - a->ay) - uy * (b->bx - a->ax);
  const float o3 = vx * (a->ay - b->ay) - vy * (a->ax - b->ax), o4 = vx * (a->by - b->ay) - vy * (a->bx - b->ax);
  if (o1 * o2 <= 0.f && o3 * o4 <= 0.f) return 1;  // the axes cross (or touch)
  const float d2 = ht_minf(ht_minf(ht_point_segment2(a->ax, a->ay, b->ax, b->ay, b->bx, b->by),
                                   ht_point_segment2(a->bx, a->by, b->ax, b->ay, b->bx, b->by)),
                           ht_minf(ht_point_segment2(b->ax, b->ay, a->ax, a->ay, a->bx, a->by),
                                   ht_point_segment2(b->bx, b->by, a->ax, a->ay, a->bx, a->by)));
  return d2 <= reach * reach;
}

// mask[i] bit j: a pixel of i next to a pixel of j is an edge (an occluding contour): not
// joined, and their centres more than the depth gap apart. Pairs whose outlines never come
// within a pixel of each other are left out, which saves looking for them row by row.
static void ht_edge_masks(const HtShape* s, float gap, unsigned int* mask) {
  for (int i = 0; i < HT_NUM_SEGMENTS; ++i) mask[i] = 0u;
  // The relation is symmetric: each pair is looked at once.
  for (int i = 0; i < HT_NUM_SEGMENTS; ++i) {
    if (s[i].y0 > s[i].y1) continue;
    const unsigned int joined = ht_joined(i);
    for (int j = i + 1; j < HT_NUM_SEGMENTS; ++j) {
      const int meet = s[j].y0 <= s[j].y1 && s[i].y0 <= s[j].y1 + 1 && s[j].y0 <= s[i].y1 + 1 &&
                       s[i].xlo <= s[j].xhi + 1.f && s[j].xlo <= s[i].xhi + 1.f;
      const unsigned int edge =
          meet && HT_FABS(s[i].zc - s[j].zc) > gap && !((joined >> j) & 1u) && ht_may_touch(&s[i], &s[j]) ? 1u : 0u;
      mask[i] |= edge << j;
      mask[j] |= edge << i;
    }
  }
}

// Is a pixel of segment c next to a pixel owned by n (HT_NONE: undrawn) an edge?
HT_INLINE int ht_edge_between(const unsigned int* mask, int c, int n) {
  return n == HT_NONE ? 1 : (int)((mask[c] >> n) & 1u);
}

// Bits of pixels [l, r] in word k (pixels 64 k .. 64 k + 63), which they must reach.
HT_INLINE HtBits ht_word_bits(int l, int r, int k) {
  const int lo = l - 64 * k, hi = r - 64 * k;
  const HtBits all = ~(HtBits)0;
  return (all >> (63 - (hi > 63 ? 63 : hi))) & (all << (lo < 0 ? 0 : lo));
}

// Index of the highest set bit of a non-zero word.
HT_INLINE int ht_top_bit(unsigned int v) {
#ifdef __OPENCL_VERSION__
  return 31 - (int)clz(v);
#else
  return 31 - __builtin_clz(v);
#endif
}

// Row y painted: `active` holds the draw ranks (positions in order) of the segments whose
// rows include y; nearest first, each shows what nearer ones left uncovered (the same pixels
// as drawing far to near and overwriting); only segments in `contoured` are listed with
// their pixels, the others only cover. cover and open span words [w0, w1].
// The depth cue of the pixels `shown` in word w of row y, drawn by segment s.
HT_INLINE void ht_depth_word(const HtShape* s, HtBits shown, int w, int y,
                             HT_GLOBAL const float* measured, float cap, unsigned int* sums) {
  while (shown != (HtBits)0) {
    const int x = 64 * w + HT_CTZ(shown);
    sums[4] += 1u;
    sums[5] += ht_depth_residual(s, x, y, measured[x], cap);
    shown &= shown - (HtBits)1;
  }
}

HT_INLINE void ht_paint_row(const HtShape* s, const int* order, unsigned int active,
                         unsigned int contoured, int y, int shift, int width, int height, int w0,
                         int w1, const short* spanL, const short* spanR, unsigned int tabled,
                         const int* base, HT_GLOBAL const HtBits* depthBits,
                         HT_GLOBAL const float* measured, float cap, unsigned int* sums, HtRow* row) {
  row->n = 0;
  row->present = 0u;
  for (int w = w0; w <= w1; ++w) row->cover[w] = row->contour[w] = (HtBits)0;
  while (active != 0u) {
    const int k = ht_top_bit(active);
    active &= ~(1u << k);
    const int i = order[k];
    int l = 0, r = 0;
    if ((tabled >> i) & 1u) {
      l = spanL[base[i] + (y >> shift)];
      r = spanR[base[i] + (y >> shift)];
      if (l > r) continue;
    } else if (!ht_row_span(&s[i], y, width, &l, &r)) {
      continue;
    }
    if (!((contoured >> i) & 1u)) {
      // No contour partner anywhere: only its coverage matters, and its depth.
      for (int w = l >> 6; w <= r >> 6; ++w) {
        const HtBits b = ht_word_bits(l, r, w);
        if (depthBits) ht_depth_word(&s[i], b & ~row->cover[w] & depthBits[w], w, y, measured, cap, sums);
        row->cover[w] |= b;
      }
      continue;
    }
    HtBits any = (HtBits)0;
    const int n = row->n;
    for (int w = l >> 6; w <= r >> 6; ++w) {
      const HtBits b = ht_word_bits(l, r, w);
      const HtBits v = b & ~row->cover[w];
      if (depthBits) ht_depth_word(&s[i], v & depthBits[w], w, y, measured, cap, sums);
      row->vis[n][w] = v;
      row->cover[w] |= b;
      any |= v;
    }
    row->seg[n] = i;
    row->l[n] = l;
    row->r[n] = r;
    row->at[i] = n;
    row->n = any != (HtBits)0 ? n + 1 : n;
    row->present |= any != (HtBits)0 ? 1u << i : 0u;
  }
  const int inImage = y >= 0 && y < height;
  for (int w = w0 - 1; w <= w1 + 1; ++w) {
    HtBits o = (HtBits)0;
    if (inImage && w >= 0 && 64 * w < width) {
      o = ht_word_bits(0, width - 1, w);
      if (w >= w0 && w <= w1) o &= ~row->cover[w];
    }
    row->open[w + 1] = o;
  }
}

// Word w of the pixels the j-th listed segment of `row` shows; 0 outside its span's words,
// where vis holds nothing.
HT_INLINE HtBits ht_vis(const HtRow* row, int j, int w) {
  return w >= row->l[j] >> 6 && w <= row->r[j] >> 6 ? row->vis[j][w] : (HtBits)0;
}

// Occluding contours between a row and the lattice row below it, each pair of partners once:
// a pixel with a partner's pixel straight below (above) is an edge, and those are the same
// columns in both rows.
HT_INLINE void ht_contours_between(HtRow* a, HtRow* b, const unsigned int* mask) {
  for (int j = 0; j < a->n; ++j) {
    unsigned int m = mask[a->seg[j]] & b->present;
    while (m != 0u) {
      const int t = ht_top_bit(m);
      m &= ~(1u << t);
      const int k = b->at[t];
      const int lo = a->l[j] > b->l[k] ? a->l[j] : b->l[k], hi = a->r[j] < b->r[k] ? a->r[j] : b->r[k];
      // lo > hi: disjoint spans, at most one word looked at, and their AND is empty.
      for (int w = lo >> 6; w <= hi >> 6; ++w) {
        const HtBits o = a->vis[j][w] & b->vis[k][w];
        a->contour[w] |= o;
        b->contour[w] |= o;
      }
    }
  }
}

// Occluding contours within a row, each pair of partners once: a pixel with a partner's
// pixel beside it is an edge, on both sides of the boundary. Bit b of word w is pixel
// 64 w + b: the left neighbour's bit moves up by one, the right neighbour's down by one.
HT_INLINE void ht_contours_beside(HtRow* a, const unsigned int* mask) {
  for (int j = 0; j < a->n; ++j) {
    const int c = a->seg[j];
    unsigned int m = mask[c] & a->present & ~((2u << c) - 1u);  // partners of higher index
    while (m != 0u) {
      const int t = ht_top_bit(m);
      m &= ~(1u << t);
      const int k = a->at[t];
      const int lo = a->l[j] > a->l[k] ? a->l[j] : a->l[k], hi = a->r[j] < a->r[k] ? a->r[j] : a->r[k];
      if (lo > hi + 1) continue;  // spans neither overlap nor touch
      // Both segments' edge pixels lie within a pixel of where their spans meet, and within
      // their own spans.
      const int first = (a->l[j] < a->l[k] ? a->l[j] : a->l[k]) >> 6;
      const int last = (a->r[j] > a->r[k] ? a->r[j] : a->r[k]) >> 6;
      const int wa = (lo - 1) >> 6 > first ? (lo - 1) >> 6 : first;
      const int wb = (hi + 1) >> 6 < last ? (hi + 1) >> 6 : last;
      for (int w = wa; w <= wb; ++w) {
        const HtBits vj = ht_vis(a, j, w), vk = ht_vis(a, k, w);
        const HtBits sj = (vj << 1) | (ht_vis(a, j, w - 1) >> 63) | (vj >> 1) | (ht_vis(a, j, w + 1) << 63);
        const HtBits sk = (vk << 1) | (ht_vis(a, k, w - 1) >> 63) | (vk >> 1) | (ht_vis(a, k, w + 1) << 63);
        a->contour[w] |= (vj & sk) | (vk & sj);
      }
    }
  }
}

// Cue sums of row `at` (sums: area pixels, skin hits, edge pixels, edge energy). A drawn
// pixel is an edge when a 4-neighbour is open (undrawn, in the image) or belongs to a contour
// partner (at->contour, gathered when the row and the one below were painted). cues: the
// row's Phi^a as bits, then where its Phi^e is not zero as bits; e2: its Phi^e squared,
// looked up only where it is not zero.
HT_INLINE void ht_rate_row(const HtRow* up, const HtRow* at, const HtRow* down, int w0, int w1,
                        HT_GLOBAL const HtBits* cues,
                        HT_GLOBAL const unsigned short* e2, unsigned int* sums) {
  HtBits edges[HT_MAX_WORDS];
  for (int w = w0; w <= w1; ++w) {
    const HtBits cover = at->cover[w];
    sums[0] += HT_POPCOUNT(cover);
    sums[1] += HT_POPCOUNT(cover & cues[w]);
    // Silhouette, one test for all segments. Bit b of word w is pixel 64 w + b: the left
    // neighbour's bit moves up by one, the right neighbour's down by one.
    const HtBits* o = at->open + 1;
    edges[w] = (cover & ((o[w] << 1) | (o[w - 1] >> 63) | (o[w] >> 1) | (o[w + 1] << 63) |
                         up->open[w + 1] | down->open[w + 1])) |
               at->contour[w];
  }
  for (int w = w0; w <= w1; ++w) {
    HtBits e = edges[w];
    sums[2] += HT_POPCOUNT(e);
    e &= cues[HT_SKIN_WORDS + w];
    while (e != (HtBits)0) {
      sums[3] += e2[64 * w + HT_CTZ(e)];
      e &= e - (HtBits)1;
    }
  }
}

// Words [w0, w1] that the outlines can reach in a row of `width` pixels.
static void ht_word_range(const HtShape* s, const int* order, int n, int width, int* w0, int* w1) {
  float lo = 3.0e38f, hi = -3.0e38f;
  for (int k = 0; k < n; ++k) {
    lo = ht_minf(lo, s[order[k]].xlo);
    hi = ht_maxf(hi, s[order[k]].xhi);
  }
  const float limit = (float)width;
  // A pixel beyond either end, against rounding in the spans.
  *w0 = ht_floori(ht_clampf(lo - 1.f, 0.f, limit - 1.f)) / 64;
  *w1 = ht_ceili(ht_clampf(hi + 1.f, 0.f, limit - 1.f)) / 64;
}

// Draw ranks of the segments whose rows include y, from the previous row's set: rows are
// visited in increasing order, so segments enter at y0 and leave after y1. byStart, byEnd:
// ranks sorted by first and by last row; *si, *ei: how many have entered and left.
HT_INLINE unsigned int ht_active(const HtShape* s, const int* order, const int* byStart,
                              const int* byEnd, int n, int y, int* si, int* ei,
                              unsigned int active) {
  while (*si < n && s[order[byStart[*si]]].y0 <= y) active |= 1u << byStart[(*si)++];
  while (*ei < n && s[order[byEnd[*ei]]].y1 < y) active &= ~(1u << byEnd[(*ei)++]);
  return active;
}

#ifdef __OPENCL_VERSION__
// ht_row_span for the eight rows y, y + step, ..., y + 7 step at once, with the same float
// operations lane by lane (so the same spans), written to L[0..7] and R[0..7] as
// ht_span_table stores them. OpenCL compilers for CPUs vectorise this; they do not vectorise
// the row loop of single spans.
HT_INLINE float8 ht_min8(float8 a, float8 b) { return select(b, a, a < b); }
HT_INLINE float8 ht_max8(float8 a, float8 b) { return select(b, a, a > b); }
HT_INLINE int8 ht_ceil8(float8 v) {
  const int8 t = convert_int8(v);  // towards zero
  return select(t, t + 1, convert_float8(t) < v);
}
HT_INLINE int8 ht_floor8(float8 v) {
  const int8 t = convert_int8(v);
  return select(t, t - 1, convert_float8(t) > v);
}
HT_INLINE void ht_row_spans8(const HtShape* s, int y, int step, int width, short* L, short* R) {
  const float8 fy = convert_float8((int8)(y) + (int8)(0, 1, 2, 3, 4, 5, 6, 7) * step);
  const float8 none = (float8)(3.0e38f), zero = (float8)(0.f);
  const int8 on0 = (fy >= s->l0y) & (fy <= s->l0y1), on1 = (fy >= s->l1y) & (fy <= s->l1y1);
  const float8 x0 = s->l0x + (fy - s->l0y) * s->l0s, x1 = s->l1x + (fy - s->l1y) * s->l1s;
  const float8 da = fy - s->ay, qa = s->ra * s->ra - da * da;
  const float8 ha = sqrt(ht_max8(qa, zero));
  float8 lo = select(none, s->ax - ha, qa >= zero);
  float8 hi = select(-none, s->ax + ha, qa >= zero);
  const float8 db = fy - s->by, qb = s->rb * s->rb - db * db;
  const float8 hb = sqrt(ht_max8(qb, zero));
  lo = ht_min8(lo, select(none, s->bx - hb, qb >= zero));
  hi = ht_max8(hi, select(-none, s->bx + hb, qb >= zero));
  lo = ht_min8(lo, select(none, x0, on0));
  hi = ht_max8(hi, select(-none, x0, on0));
  lo = ht_min8(lo, select(none, x1, on1));
  hi = ht_max8(hi, select(-none, x1, on1));
  // Rows crossing both tangent lines: the lines alone (ht_row_span's first case).
  const int8 both = on0 & on1;
  lo = select(lo, ht_min8(x0, x1), both);
  hi = select(hi, ht_max8(x0, x1), both);
  const float limit = (float)width;
  const int8 a = ht_ceil8(ht_min8(ht_max8(lo, (float8)(-1.f)), (float8)(limit)));
  const int8 b = ht_floor8(ht_min8(ht_max8(hi, (float8)(-1.f)), (float8)(limit)));
  const int8 cl = select(a, (int8)(0), a < 0), cr = select(b, (int8)(width - 1), b > width - 1);
  const int8 ok = (lo <= hi) & (cl <= cr);
  vstore8(convert_short8(select((int8)(1), cl, ok)), 0, L);
  vstore8(convert_short8(select((int8)(0), cr, ok)), 0, R);
}
#endif

// Spans of every drawn segment over its lattice rows in [y0, y1] and [yLo, yHi] (the rows
// to be painted), row after row: lattice row y of segment i is at spanL/R[base[i] +
// (y >> shift)]; empty rows get l > r. When they would not all fit, the rest are left out
// of `tabled` and cut row by row instead.
static unsigned int ht_span_table(const HtShape* s, const int* order, int n, int shift, int yLo,
                                  int yHi, int width, short* spanL, short* spanR, int* base) {
  int used = 0;
  unsigned int tabled = 0u;
  for (int k = 0; k < n; ++k) {
    const int i = order[k];
    const HtShape q = s[i];
    const int top = q.y0 > yLo ? q.y0 : yLo, bottom = q.y1 < yHi ? q.y1 : yHi;
    const int first = ((top + (1 << shift) - 1) >> shift) << shift;  // first lattice row (top >= 0)
    const int rows = bottom >= first ? ((bottom - first) >> shift) + 1 : 0;
    if (used + rows > HT_MAX_SPANS) continue;
    tabled |= 1u << i;
    base[i] = used - (first >> shift);
    short* L = spanL + used;
    short* R = spanR + used;
    int j = 0;
#ifdef __OPENCL_VERSION__
    for (; j + 8 <= rows; j += 8) ht_row_spans8(&q, first + (j << shift), 1 << shift, width, L + j, R + j);
#endif
    for (; j < rows; ++j) {
      int l = 0, r = 0;
      const int ok = ht_row_span(&q, first + (j << shift), width, &l, &r);
      L[j] = (short)(ok ? l : 1);
      R[j] = (short)(ok ? r : 0);
    }
    used += rows;
  }
  return tabled;
}

// Which of three row slots lattice row y (>= -step) uses: the row above, this row and the
// row below are always in different ones.
HT_INLINE int ht_slot(int y, int shift) { return ((y >> shift) + 3) % 3; }

// Cue sums of one view over the lattice rows (step 1 << shift) in [yBegin, yEnd), clipped
// to the rows the model covers. shapes: HT_NUM_SEGMENTS outlines; cues: height rows of
// HT_CUE_ROW_WORDS words (ht_rate_row); e2: height x width Phi^e squared. width must not
// exceed 64 HT_MAX_WORDS.
static void ht_rate_rows(const HtShape* shapes, float gap, int shift, int width, int height,
                         int yBegin, int yEnd, HT_GLOBAL const HtBits* cues,
                         HT_GLOBAL const unsigned short* e2, HT_GLOBAL const float* depth,
                         float depthCap, unsigned int* sums) {
  int order[HT_NUM_SEGMENTS], byStart[HT_NUM_SEGMENTS], byEnd[HT_NUM_SEGMENTS];
  unsigned int mask[HT_NUM_SEGMENTS];
  HtRow rows[3];
  for (int k = 0; k < HT_NUM_SUMS; ++k) sums[k] = 0u;
  const int n = ht_draw_order(shapes, order);
  if (n == 0) return;
  // Ranks by first and by last row (insertion sorts of at most 19).
  for (int k = 0; k < n; ++k) {
    int a = k, b = k;
    while (a > 0 && shapes[order[byStart[a - 1]]].y0 > shapes[order[k]].y0) { byStart[a] = byStart[a - 1]; --a; }
    byStart[a] = k;
    while (b > 0 && shapes[order[byEnd[b - 1]]].y1 > shapes[order[k]].y1) { byEnd[b] = byEnd[b - 1]; --b; }
    byEnd[b] = k;
  }
  const int step = 1 << shift;
  int ymin = shapes[order[byStart[0]]].y0, ymax = shapes[order[byEnd[n - 1]]].y1;
  if (yBegin > ymin) ymin = yBegin;
  if (yEnd - 1 < ymax) ymax = yEnd - 1;
  ymin = ((ymin + step - 1) >> shift) << shift;  // rows are >= 0 here
  if (ymin > ymax) return;  // a band of rows the model misses
  ht_edge_masks(shapes, gap, mask);
  unsigned int contoured = 0u;  // segments with a contour partner
  for (int i = 0; i < HT_NUM_SEGMENTS; ++i) contoured |= (mask[i] != 0u ? 1u : 0u) << i;
  int w0 = 0, w1 = 0;
  ht_word_range(shapes, order, n, width, &w0, &w1);
  short spanL[HT_MAX_SPANS], spanR[HT_MAX_SPANS];
  int base[HT_NUM_SEGMENTS];
  const unsigned int tabled =
      ht_span_table(shapes, order, n, shift, ymin - step, ymax + step, width, spanL, spanR, base);
  int si = 0, ei = 0;
  unsigned int active = 0u;
  // Rows are painted one lattice row ahead of the one rated, into slots by lattice row
  // modulo 3 (the row above, this row and the row below); each painted row gets its contours
  // beside and with the row painted before it (none before the first).
  for (int y = ymin - step; y <= ymax + step; y += step) {
    HtRow* painted = &rows[ht_slot(y, shift)];
    active = ht_active(shapes, order, byStart, byEnd, n, y, &si, &ei, active);
    // The depth cue is summed as a row is painted, on the rows that are rated.
    const int rated = y >= ymin && y <= ymax;
    ht_paint_row(shapes, order, active, contoured, y, shift, width, height, w0, w1, spanL, spanR, tabled, base,
                 rated ? cues + (size_t)y * HT_CUE_ROW_WORDS + 2 * HT_SKIN_WORDS : 0,
                 depth + (size_t)(rated ? y : 0) * width, depthCap, sums, painted);
    ht_contours_beside(painted, mask);
    if (y == ymin - step) continue;
    ht_contours_between(&rows[ht_slot(y - step, shift)], painted, mask);
    if (y == ymin) continue;
    const int above = y - step;  // its row below is now complete
    ht_rate_row(&rows[ht_slot(above - step, shift)], &rows[ht_slot(above, shift)], painted, w0, w1,
                cues + (size_t)above * HT_CUE_ROW_WORDS, e2 + (size_t)above * width, sums);
  }
}
