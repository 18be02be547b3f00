/* Embree ray packets (rtcIntersect16) for the ray caster: embreex only binds single rays (rtcIntersect1).
 * Built on first use by sim/sensors/packets.py; Embree's functions come in as pointers, so nothing is linked.
 * Ray layout: Embree 4's RTCRay16; the hit half is given ample room (its size depends on Embree's build options). */
#include <math.h>

typedef struct __attribute__((aligned(64))) {
  float org_x[16], org_y[16], org_z[16], tnear[16];
  float dir_x[16], dir_y[16], dir_z[16], time[16];
  float tfar[16];
  unsigned mask[16], id[16], flags[16];
  unsigned hit[16 * 64];  /* RTCHit16: Ng_x, Ng_y, Ng_z, u, v, primID, geomID, instID... */
} RayHit16;

typedef void (*intersect16_fn)(const int *valid, void *scene, RayHit16 *rayhit, void *args);

#define GEOM_ID(rh, i) ((rh).hit[16 * 6 + (i)])
#define INVALID_ID 0xFFFFFFFFu

static void fill(RayHit16 *rh, int i, const float *o, float dx, float dy, float dz, float tfar) {
  rh->org_x[i] = o[0]; rh->org_y[i] = o[1]; rh->org_z[i] = o[2]; rh->tnear[i] = 0.0f;
  rh->dir_x[i] = dx; rh->dir_y[i] = dy; rh->dir_z[i] = dz; rh->time[i] = 0.0f;
  rh->tfar[i] = tfar; rh->mask[i] = 0xFFFFFFFFu; rh->id[i] = 0; rh->flags[i] = 0;
  GEOM_ID(*rh, i) = INVALID_ID;
}

/* Intersect the packet (its first n lanes valid) and write the n distances to out, INFINITY where nothing is hit. */
static void intersect_into(intersect16_fn intersect, void *scene, RayHit16 *rh, const int *valid, int n, float *out) {
  intersect(valid, scene, rh, 0);
  for (int i = 0; i < n; i++)
    out[i] = GEOM_ID(*rh, i) == INVALID_ID ? INFINITY : rh->tfar[i];
}

/* Rays r in [0, m) from origin r / org_every (a camera's rays share one) along unit dir[r]; tfar[r] holds the bound
 * on input and the hit distance on output, INFINITY where nothing is hit within the bound. */
void cast16(void *fn, void *scene, long m, long org_every, const float *org, const float *dir, float *tfar) {
  intersect16_fn intersect = (intersect16_fn)fn;
  RayHit16 rh;
  int valid[16] __attribute__((aligned(64)));
  for (long s = 0; s < m; s += 16) {
    int n = m - s < 16 ? (int)(m - s) : 16;
    for (int i = 0; i < 16; i++) {
      long r = s + (i < n ? i : 0);
      valid[i] = i < n ? -1 : 0;
      fill(&rh, i, org + 3 * (r / org_every), dir[3 * r], dir[3 * r + 1], dir[3 * r + 2], tfar[r]);
    }
    intersect_into(intersect, scene, &rh, valid, n, tfar + s);
  }
}

/* Camera bundles b in [0, k): p rays from org[b] along rot[b] (row-major 3x3) applied to dirs[cam[b]] ((c, p, 3),
 * unit, the camera's rays in the base frame); tfar[p] bounds ray j of every bundle; out (k, p) as in cast16. */
void cast16_cameras(void *fn, void *scene, long k, long p, const float *org, const float *rot, const float *dirs,
                    const long *cam, const float *tfar, float *out) {
  intersect16_fn intersect = (intersect16_fn)fn;
  RayHit16 rh;
  int valid[16] __attribute__((aligned(64)));
  for (long b = 0; b < k; b++) {
    const float *R = rot + 9 * b, *d0 = dirs + 3 * p * cam[b];
    for (long s = 0; s < p; s += 16) {
      int n = p - s < 16 ? (int)(p - s) : 16;
      for (int i = 0; i < 16; i++) {
        long j = s + (i < n ? i : 0);
        const float *d = d0 + 3 * j;
        valid[i] = i < n ? -1 : 0;
        fill(&rh, i, org + 3 * b, R[0] * d[0] + R[1] * d[1] + R[2] * d[2], R[3] * d[0] + R[4] * d[1] + R[5] * d[2],
             R[6] * d[0] + R[7] * d[1] + R[8] * d[2], tfar[j]);
      }
      intersect_into(intersect, scene, &rh, valid, n, out + b * p + s);
    }
  }
}
