/* Steps 1 and 2a of the depth noise model (sim/sensors/noise.py) in one pass over a (B, H, W) float32 batch: clip,
 * the Sobel edge mask, its dilation, and the list of edge pixels. numpy / OpenCV need ~10 full-batch passes and
 * copies for the same (noise.edge_mask); the random part of the edge noise stays in numpy (the seeded generator).
 * Built on first use by sim/sensors/native.py. */
#include <math.h>
#include <stdlib.h>

static inline float clip1(float v, float lo, float hi) {
  return v >= lo ? (v < hi ? v : hi) : hi; /* NaN, -inf and too-close read empty; +inf and far read max */
}

/* dst = clip(src); idx = flat indices (C order) of pixels within `width` px of a Sobel gradient magnitude > thr8
 * (borders replicated, as cv2.BORDER_REPLICATE). Returns the number of indices written (idx holds B * H * W). */
long clip_edges(const float *restrict src, float *restrict dst, long b, int h, int w, float lo, float hi, float thr8,
                int width, long *restrict idx) {
  long n = 0, hw = (long)h * w, pw = w + 2;
  float *restrict pad = malloc(sizeof(float) * (h + 2) * pw);
  unsigned char *edge = malloc(2 * hw), *tmp = edge + hw;
  if (!pad || !edge) { free(pad); free(edge); return -1; }
  for (long i = 0; i < b; i++) {
    const float *s = src + i * hw;
    float *d = dst + i * hw;
    for (int r = 0; r < h; r++) { /* clip into dst and into the border-replicated copy */
      float *p = pad + (r + 1) * pw + 1;
      for (int c = 0; c < w; c++) p[c] = clip1(s[r * w + c], lo, hi);
      for (int c = 0; c < w; c++) d[r * w + c] = p[c];
      p[-1] = p[0];
      p[w] = p[w - 1];
    }
    for (int c = 0; c < pw; c++) {
      pad[c] = pad[pw + c];
      pad[(h + 1) * pw + c] = pad[h * pw + c];
    }
    for (int r = 0; r < h; r++) {
      const float *up = pad + r * pw + 1, *mid = up + pw, *dn = mid + pw;
      unsigned char *restrict e = edge + r * w;
      for (int c = 0; c < w; c++) {
        float gx = (up[c + 1] - up[c - 1]) + 2.0f * (mid[c + 1] - mid[c - 1]) + (dn[c + 1] - dn[c - 1]);
        float gy = (dn[c - 1] - up[c - 1]) + 2.0f * (dn[c] - up[c]) + (dn[c + 1] - up[c + 1]);
        e[c] = sqrtf(gx * gx + gy * gy) > thr8;
      }
    }
    /* box dilation, rows then columns; a window clipped at the border is the union of its in-range offsets */
    for (int o = 1; o <= width; o++)
      for (int r = 0; r < h; r++) {
        unsigned char *restrict t = tmp + r * w;
        const unsigned char *e = edge + r * w;
        if (o == 1)
          for (int c = 0; c < w; c++) t[c] = e[c];
        for (int c = 0; c + o < w; c++) t[c] |= e[c + o];
        for (int c = o; c < w; c++) t[c] |= e[c - o];
      }
    for (int o = 1; o <= width && o < h; o++)
      for (int r = 0; r < h; r++) {
        unsigned char *restrict e = edge + r * w;
        if (o == 1)
          for (int c = 0; c < w; c++) e[c] = tmp[r * w + c];
        if (r + o < h)
          for (int c = 0; c < w; c++) e[c] |= tmp[(r + o) * w + c];
        if (r >= o)
          for (int c = 0; c < w; c++) e[c] |= tmp[(r - o) * w + c];
      }
    if (width >= h) /* every row sees every other: the OR of all rows */
      for (int r = 0; r < h; r++)
        for (int j = 0; j < h; j++)
          for (int c = 0; c < w; c++) edge[r * w + c] |= tmp[j * w + c];
    for (long k = 0; k < hw; k += 8) { /* skip empty runs eight pixels at a time */
      unsigned char any = 0;
      for (int j = 0; j < 8 && k + j < hw; j++) any |= edge[k + j];
      if (!any) continue;
      for (int j = 0; j < 8 && k + j < hw; j++)
        if (edge[k + j]) idx[n++] = i * hw + k + j;
    }
  }
  free(pad);
  free(edge);
  return n;
}
