/* truck_fmu_road.h: the FMU's built-in road, included once by fmi2_truck.c.
 *
 * road = 0: the road inputs u_rear, u_front, u_rear_dot, u_front_dot are inputs.
 * road = 1: the paper's road (CasADi's C of the toolkit's PaperRoad profile).
 * road = 2: an ISO 8608 road of class road_class (1 = A .. 8 = H) and seed road_seed,
 *           the toolkit's ISO8608Road(class, speed, seed=seed) with its defaults:
 *           the same waves (baked in here), the same random phases (NumPy's
 *           default_rng(seed).uniform(0, 2 pi, n): SeedSequence and PCG64, below).
 * Either road is driven at road_speed; the rear wheel meets it a13 + a23 later.
 */
#ifndef TRUCK_FMU_ROAD_H
#define TRUCK_FMU_ROAD_H

#include <math.h>
#include <stdint.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef unsigned __int128 u128;

/* NumPy's SeedSequence(seed).generate_state(4, uint64) (pool of 4 words). */
static void seed_sequence(uint64_t seed, uint64_t out[4]) {
    uint32_t entropy[2], pool[4], words[8], hash = 0x43b0d7e5u;
    int n = 0, i, j;
    do {
        entropy[n++] = (uint32_t)(seed & 0xffffffffu);
        seed >>= 32;
    } while (seed && n < 2);
#define HASHMIX(v, out_)                  \
    do {                                  \
        uint32_t v_ = (v) ^ hash;         \
        hash *= 0x931e8875u;              \
        v_ *= hash;                       \
        v_ ^= v_ >> 16;                   \
        (out_) = v_;                      \
    } while (0)
#define MIX(x, y) ((uint32_t)((0xca01f9ddu * (x) - 0x4973f715u * (y))))
    for (i = 0; i < 4; i++) HASHMIX(i < n ? entropy[i] : 0u, pool[i]);
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++)
            if (i != j) {
                uint32_t h, r;
                HASHMIX(pool[i], h);
                r = MIX(pool[j], h);
                pool[j] = r ^ (r >> 16);
            }
    hash = 0x8b51f9ddu;
    for (i = 0; i < 8; i++) {
        uint32_t v = pool[i % 4] ^ hash;
        hash *= 0x58f38dedu;
        v *= hash;
        v ^= v >> 16;
        words[i] = v;
    }
#undef HASHMIX
#undef MIX
    for (i = 0; i < 4; i++) out[i] = (uint64_t)words[2 * i] | ((uint64_t)words[2 * i + 1] << 32);
}

/* NumPy's PCG64 (XSL-RR 128/64), seeded as numpy.random.default_rng(seed) seeds it. */
typedef struct { u128 state, inc; } Pcg64;

static const u128 PCG_MULT = ((u128)2549297995355413924ULL << 64) + 4865540595714422341ULL;

static void pcg64_seed(Pcg64 *g, uint64_t seed) {
    uint64_t s[4];
    seed_sequence(seed, s);
    g->state = 0;
    g->inc = ((((u128)s[2] << 64) + s[3]) << 1) | 1u;
    g->state = g->state * PCG_MULT + g->inc;
    g->state += ((u128)s[0] << 64) + s[1];
    g->state = g->state * PCG_MULT + g->inc;
}

static uint64_t pcg64_next(Pcg64 *g) {
    uint64_t v;
    unsigned rot;
    g->state = g->state * PCG_MULT + g->inc;
    v = (uint64_t)(g->state >> 64) ^ (uint64_t)g->state;
    rot = (unsigned)(g->state >> 122);
    return (v >> rot) | (v << ((64u - rot) & 63u));
}

/* The ISO 8608 road's phases for a seed: default_rng(seed).uniform(0, 2 pi, n). */
static void iso_phases(uint64_t seed, double phase[ISO_N_WAVES]) {
    Pcg64 g;
    int i;
    pcg64_seed(&g, seed);
    for (i = 0; i < ISO_N_WAVES; i++)
        phase[i] = 0.0 + 2.0 * M_PI * ((double)(pcg64_next(&g) >> 11) * (1.0 / 9007199254740992.0));
}

/* Height z (m) and slope dz/dx of the ISO road at distance x (m): ISO8608Road.profile. */
static void iso_height(int road_class, const double phase[ISO_N_WAVES], double x, double *z,
                       double *dz) {
    const double *a = iso_amplitudes[road_class - 1];
    const double L = ISO_LENGTH, T = ISO_TAPER;
    double s = 0.0, ds = 0.0, f = 1.0, df = 0.0;
    int i;
    *z = *dz = 0.0;
    if (x < 0.0 || x > L) return;
    for (i = 0; i < ISO_N_WAVES; i++) {
        const double w = 2.0 * M_PI * iso_frequencies[i];
        s += a[i] * sin(w * x + phase[i]);
        ds += a[i] * w * cos(w * x + phase[i]);
    }
    if (x < T) {
        f = 0.5 * (1.0 - cos(M_PI * x / T));
        df = 0.5 * M_PI / T * sin(M_PI * x / T);
    } else if (x > L - T) {
        f = 0.5 * (1.0 - cos(M_PI * (L - x) / T));
        df = -0.5 * M_PI / T * sin(M_PI * (L - x) / T);
    }
    *z = f * s;
    *dz = df * s + f * ds;
}

#endif
