/* Force per cell, from a script (time, F1..F4 in N, linearly interpolated, the last row held)
 * or set live; the chip model asks for it at each conversion. */
#ifndef FORCES_H
#define FORCES_H

#define N_CELLS 4

typedef struct {
	double t;           /* seconds from the start of the script */
	double f[N_CELLS];  /* newtons */
} force_row_t;

typedef struct {
	force_row_t *rows;
	int n_rows;
	int playing;        /* a script is running */
	double start_s;     /* simulated time at which it started */
	double live[N_CELLS];
} forces_t;

/* Read a script: lines "t f1 f2 f3 f4" (spaces, tabs or commas), '#' comments. Returns 0, or -1
 * with a message naming the line in err. Times must increase. */
int forces_load(forces_t *fs, const char *path, char *err, int err_len);
void forces_play(forces_t *fs, double now_s);
void forces_set_live(forces_t *fs, const double f[N_CELLS]);
double forces_at(const forces_t *fs, int cell, double now_s);
void forces_free(forces_t *fs);

#endif
