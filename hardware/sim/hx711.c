#include "hx711.h"

#include <math.h>
#include <string.h>

#include "avr_ioport.h"
#include "sim_cycle_timers.h"
#include "sim_irq.h"

#define POWER_DOWN_US 60
#define SETTLE_PERIODS 4
#define BURST_GAP_US 20 /* SCK low longer than this ends a burst */

static uint64_t now_cycles(hx711_bank_t *b) { return *b->time_base + b->avr->cycle; }

static double cycles_per_us(hx711_bank_t *b) { return b->avr->frequency / 1e6; }

static uint64_t next_random(hx711_bank_t *b)
{
	/* xorshift64*: deterministic per seed, so a failing run can be repeated */
	b->rng ^= b->rng >> 12;
	b->rng ^= b->rng << 25;
	b->rng ^= b->rng >> 27;
	return b->rng * 2685821657736338717ULL;
}

static double uniform(hx711_bank_t *b) { return ((next_random(b) >> 11) + 0.5) / 9007199254740992.0; }

static double gaussian(hx711_bank_t *b)
{
	return sqrt(-2.0 * log(uniform(b))) * cos(2.0 * M_PI * uniform(b));
}

static void drive_dout(hx711_bank_t *b, int k, int level)
{
	b->chip[k].dout = level;
	/* Declare the DOUT pins externally driven, or the AVR's pull-ups would override them. */
	avr_ioport_external_t ext = {.name = b->port, .mask = 0, .value = 0};
	for (int i = 0; i < N_CELLS; i++) {
		ext.mask |= 1 << b->dout_pin[i];
		ext.value |= (b->chip[i].dout ? 1 : 0) << b->dout_pin[i];
	}
	avr_ioctl(b->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(b->port), &ext);
	avr_raise_irq(b->dout_irq[k], level);
}

static int32_t clip24(double v)
{
	if (v >= 8388607.0)
		return 8388607;
	if (v <= -8388608.0)
		return -8388608;
	return (int32_t)lrint(v);
}

static int32_t conversion_counts(hx711_chip_t *c)
{
	hx711_bank_t *b = c->bank;
	if (c->saturate)
		return 8388607;
	double noise = c->noise_counts * gaussian(b);
	if (c->gain_pulses == 26) /* channel B: nothing connected, a small offset */
		return clip24(c->offset / 16.0 + noise / 4.0);
	double gain = c->gain_pulses == 27 ? 0.5 : 1.0;
	double t_s = now_cycles(b) / (double)b->avr->frequency;
	double force = forces_at(b->forces, c->index, t_s);
	return clip24(gain * (c->offset + c->counts_per_n * force + noise));
}

static void convert(hx711_chip_t *c)
{
	if (!c->powered)
		return;
	c->conversions++;
	if (c->dead)
		return; /* DOUT stays high: the firmware sees a chip that never gets ready */
	if (c->reading) {
		if (c->pulses < 25) {
			c->lost_mid_read++; /* a read is shifting out: keep its data */
			return;
		}
		c->gain_pulses = c->pulses > 27 ? 27 : c->pulses;
		c->reading = 0;
	}
	if (c->ready)
		c->overwritten++;
	c->data = (uint32_t)conversion_counts(c) & 0xFFFFFFu;
	c->ready = 1;
	drive_dout(c->bank, c->index, 0);
}

static avr_cycle_count_t conversion_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
	hx711_chip_t *c = param;
	(void)avr;
	(void)when;
	convert(c);
	c->next_conv += c->period;
	return (avr_cycle_count_t)(c->next_conv - *c->bank->time_base);
}

static void schedule_conversion(hx711_chip_t *c)
{
	hx711_bank_t *b = c->bank;
	avr_cycle_timer_cancel(b->avr, conversion_timer, c);
	double delta = c->next_conv - (double)now_cycles(b);
	avr_cycle_timer_register(b->avr, delta > 1 ? (avr_cycle_count_t)delta : 1, conversion_timer, c);
}

static void power_up(hx711_bank_t *b, double first_in_periods_extra)
{
	for (int k = 0; k < N_CELLS; k++) {
		hx711_chip_t *c = &b->chip[k];
		c->powered = 1;
		c->ready = 0;
		c->reading = 0;
		c->pulses = 0;
		c->gain_pulses = 25;
		c->next_conv = now_cycles(b) + (SETTLE_PERIODS + first_in_periods_extra * uniform(b)) * c->period;
		schedule_conversion(c);
		drive_dout(b, k, 1);
	}
}

static avr_cycle_count_t power_down_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
	hx711_bank_t *b = param;
	(void)avr;
	(void)when;
	if (!b->sck)
		return 0;
	b->powered_down = 1;
	b->power_downs++;
	for (int k = 0; k < N_CELLS; k++) {
		hx711_chip_t *c = &b->chip[k];
		c->powered = 0;
		c->ready = 0;
		c->reading = 0;
		avr_cycle_timer_cancel(b->avr, conversion_timer, c);
		drive_dout(b, k, 1);
	}
	return 0;
}

static void close_burst(hx711_bank_t *b)
{
	if (!b->burst_pulses)
		return;
	uint64_t d = b->burst_end - b->burst_start;
	if (!b->bursts || d < b->burst_cycles_min)
		b->burst_cycles_min = d;
	if (d > b->burst_cycles_max)
		b->burst_cycles_max = d;
	b->burst_cycles_sum += d;
	b->bursts++;
	if (b->burst_pulses != 25)
		b->bursts_not_25++;
	b->burst_pulses = 0;
}

void hx711_flush_burst(hx711_bank_t *b)
{
	if (!b->sck && now_cycles(b) - b->last_fall > BURST_GAP_US * cycles_per_us(b))
		close_burst(b);
}

static void sck_rise(hx711_bank_t *b, uint64_t now)
{
	int new_burst = now - b->last_fall > BURST_GAP_US * cycles_per_us(b);
	if (new_burst) {
		close_burst(b);
		b->burst_start = now;
	}
	b->burst_pulses++;
	avr_cycle_timer_register_usec(b->avr, POWER_DOWN_US, power_down_timer, b);
	for (int k = 0; k < N_CELLS; k++) {
		hx711_chip_t *c = &b->chip[k];
		if (!c->powered || c->dead)
			continue;
		if (c->reading && c->pulses >= 25 && new_burst) {
			/* the previous read is complete; its pulse count picks the gain */
			c->gain_pulses = c->pulses > 27 ? 27 : c->pulses;
			c->reading = 0;
		}
		if (!c->reading) {
			if (!c->ready)
				continue; /* not ready at the first edge: this burst is not for it */
			c->reading = 1;
			c->pulses = 0;
			c->reads++;
			if (c->slips > 0) {
				/* This edge never reaches the chip: it shifts out one pulse late, so the
				 * firmware's 25th pulse meets its last data bit. An even count keeps that
				 * bit 0 (DOUT low in a gain pulse: what a desync check can see). */
				c->slips--;
				c->slipped++;
				c->data &= ~1u;
				continue;
			}
		}
		c->pulses++;
		if (c->pulses <= 24)
			drive_dout(b, k, (c->data >> (24 - c->pulses)) & 1);
		else if (c->pulses == 25) {
			c->ready = 0;
			drive_dout(b, k, 1);
		}
	}
}

static void sck_changed(struct avr_irq_t *irq, uint32_t value, void *param)
{
	hx711_bank_t *b = param;
	(void)irq;
	uint64_t now = now_cycles(b);
	int level = value & 1;
	if (level == b->sck)
		return;
	b->sck = level;
	if (level) {
		b->sck_rise = now;
		sck_rise(b, now);
		return;
	}
	uint64_t high = now - b->sck_rise;
	if (high > b->sck_high_max)
		b->sck_high_max = high;
	b->last_fall = b->burst_end = now;
	avr_cycle_timer_cancel(b->avr, power_down_timer, b);
	if (b->powered_down) {
		b->powered_down = 0;
		power_up(b, 0.0);
	}
}

void hx711_attach(hx711_bank_t *b, avr_t *avr, uint64_t *time_base, const forces_t *forces,
                  const hx711_config_t *cfg, char port, const int dout_pin[N_CELLS], int sck_pin)
{
	memset(b, 0, sizeof *b);
	b->avr = avr;
	b->time_base = time_base;
	b->forces = forces;
	b->port = port;
	b->rng = cfg->seed * 0x9E3779B97F4A7C15ULL + 1;
	for (int k = 0; k < N_CELLS; k++) {
		hx711_chip_t *c = &b->chip[k];
		c->bank = b;
		c->index = k;
		c->period = avr->frequency / (cfg->rate_hz * (1.0 + cfg->ppm[k] * 1e-6));
		c->offset = cfg->offset[k];
		c->counts_per_n = cfg->counts_per_n[k];
		c->noise_counts = cfg->noise_n * cfg->counts_per_n[k];
		c->dout = 1;
		b->dout_pin[k] = dout_pin[k];
		b->dout_irq[k] = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), dout_pin[k]);
	}
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), sck_pin), sck_changed, b);
	/* Power-on: each chip's first conversion after the settling time, at its own phase. */
	power_up(b, 1.0);
}

void hx711_rearm(hx711_bank_t *b)
{
	b->sck = 0;
	b->powered_down = 0;
	for (int k = 0; k < N_CELLS; k++) {
		hx711_chip_t *c = &b->chip[k];
		if (c->powered)
			schedule_conversion(c);
		/* The reset cleared the PIN register: drive DOUT again (a toggle, since the pin IRQ
		 * only passes changes). */
		int level = c->dout;
		drive_dout(b, k, !level);
		drive_dout(b, k, level);
	}
}

void hx711_set_dead(hx711_bank_t *b, int chip, int dead)
{
	hx711_chip_t *c = &b->chip[chip];
	c->dead = dead;
	if (dead) {
		c->ready = 0;
		c->reading = 0;
		drive_dout(b, chip, 1);
	}
}

void hx711_set_saturate(hx711_bank_t *b, int chip, int saturate) { b->chip[chip].saturate = saturate; }

void hx711_add_slips(hx711_bank_t *b, int chip, int n) { b->chip[chip].slips += n > 0 ? n : 0; }
