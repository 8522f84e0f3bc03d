#include "forces.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int forces_load(forces_t *fs, const char *path, char *err, int err_len)
{
	FILE *f = fopen(path, "r");
	if (!f) {
		snprintf(err, err_len, "cannot open force script %s", path);
		return -1;
	}
	force_row_t *rows = NULL;
	int n = 0, cap = 0, line_no = 0;
	char line[512];
	while (fgets(line, sizeof line, f)) {
		line_no++;
		char *hash = strchr(line, '#');
		if (hash)
			*hash = 0;
		for (char *c = line; *c; c++)
			if (*c == ',' || *c == '\t')
				*c = ' ';
		double v[5];
		char extra;
		int got = sscanf(line, "%lf %lf %lf %lf %lf %c", &v[0], &v[1], &v[2], &v[3], &v[4], &extra);
		if (got <= 0) {
			int blank = 1;
			for (char *c = line; *c; c++)
				if (*c != ' ' && *c != '\n' && *c != '\r')
					blank = 0;
			if (blank)
				continue;
		}
		if (got != 5) {
			snprintf(err, err_len, "%s:%d: expected 't f1 f2 f3 f4'", path, line_no);
			goto fail;
		}
		if (n && v[0] <= rows[n - 1].t) {
			snprintf(err, err_len, "%s:%d: times must increase", path, line_no);
			goto fail;
		}
		if (n == cap) {
			cap = cap ? 2 * cap : 64;
			rows = realloc(rows, cap * sizeof *rows);
		}
		rows[n].t = v[0];
		memcpy(rows[n].f, v + 1, sizeof rows[n].f);
		n++;
	}
	fclose(f);
	if (!n) {
		snprintf(err, err_len, "%s: no rows", path);
		free(rows);
		return -1;
	}
	free(fs->rows);
	fs->rows = rows;
	fs->n_rows = n;
	fs->playing = 0;
	return 0;
fail:
	fclose(f);
	free(rows);
	return -1;
}

void forces_play(forces_t *fs, double now_s)
{
	fs->playing = fs->n_rows > 0;
	fs->start_s = now_s;
}

void forces_set_live(forces_t *fs, const double f[N_CELLS])
{
	memcpy(fs->live, f, sizeof fs->live);
	fs->playing = 0;
}

double forces_at(const forces_t *fs, int cell, double now_s)
{
	if (!fs->playing)
		return fs->live[cell];
	double t = now_s - fs->start_s;
	const force_row_t *r = fs->rows;
	if (t <= r[0].t)
		return r[0].f[cell];
	for (int i = 1; i < fs->n_rows; i++) {
		if (t <= r[i].t) {
			double a = (t - r[i - 1].t) / (r[i].t - r[i - 1].t);
			return r[i - 1].f[cell] + a * (r[i].f[cell] - r[i - 1].f[cell]);
		}
	}
	return r[fs->n_rows - 1].f[cell];
}

void forces_free(forces_t *fs)
{
	free(fs->rows);
	fs->rows = NULL;
	fs->n_rows = 0;
	fs->playing = 0;
}
