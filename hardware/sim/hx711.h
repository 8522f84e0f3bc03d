/* Four HX711 24-bit bridge ADCs on the AVR's pins: one shared SCK, one DOUT each.
 *
 * Per chip: a free-running conversion clock (80 samples/s, each chip a few hundred ppm off),
 * DOUT low when a conversion is ready, 24 bits MSB first, one per SCK rising edge; the 25th
 * pulse pulls DOUT high, and 25/26/27 pulses select A/128, B/32, A/64 for the next conversion.
 * A chip that is not ready when a burst starts ignores it. SCK high for more than 60 us powers
 * every chip down; SCK low again resets them (gain 128) and the first conversion comes after the
 * settling time (4 periods). Faults: a chip can stop answering (DOUT stays high), saturate, or
 * slip: miss the first SCK pulse of a read, so that it shifts out one pulse late (desync). */
#ifndef HX711_H
#define HX711_H

#include <stdint.h>

#include "forces.h"
#include "sim_avr.h"

typedef struct hx711_bank hx711_bank_t;

typedef struct {
	hx711_bank_t *bank;
	int index;
	double period;          /* cycles per conversion */
	double next_conv;       /* absolute cycle (board time base) of the next conversion */
	int32_t offset;         /* counts at zero force */
	double counts_per_n;
	double noise_counts;    /* 1 sigma */
	int dead, saturate;     /* injected faults */
	int slips;              /* reads still to come that miss their first SCK pulse */
	int powered;
	int ready;              /* a conversion waits to be read */
	int dout;
	uint32_t data;          /* 24-bit two's complement */
	int reading, pulses;    /* the read in progress */
	int gain_pulses;        /* 25, 26 or 27: input and gain of the next conversion */
	uint64_t conversions, reads, overwritten, lost_mid_read, slipped;
} hx711_chip_t;

struct hx711_bank {
	avr_t *avr;
	uint64_t *time_base;    /* cycles before the last AVR reset (the board's clock) */
	const forces_t *forces;
	hx711_chip_t chip[N_CELLS];
	avr_irq_t *dout_irq[N_CELLS];
	int dout_pin[N_CELLS];
	char port;
	int sck;
	uint64_t sck_rise, last_fall;
	int powered_down;
	uint64_t rng;
	/* statistics */
	uint64_t sck_high_max, power_downs;
	uint64_t burst_start, burst_end;
	int burst_pulses;
	uint64_t bursts, burst_cycles_min, burst_cycles_max, burst_cycles_sum, bursts_not_25;
};

typedef struct {
	double rate_hz;
	double ppm[N_CELLS];
	int32_t offset[N_CELLS];
	double counts_per_n[N_CELLS];
	double noise_n;
	uint64_t seed;
} hx711_config_t;

/* Connect the chips: DOUT of chip k on port pin dout_pin[k], SCK on sck_pin (same port). */
void hx711_attach(hx711_bank_t *b, avr_t *avr, uint64_t *time_base, const forces_t *forces,
                  const hx711_config_t *cfg, char port, const int dout_pin[N_CELLS], int sck_pin);
/* After an AVR reset (which drops every cycle timer and clears the pin registers). */
void hx711_rearm(hx711_bank_t *b);
void hx711_set_dead(hx711_bank_t *b, int chip, int dead);
void hx711_set_saturate(hx711_bank_t *b, int chip, int saturate);
/* The chip's next n reads each miss their first SCK pulse (a glitch on the clock line). */
void hx711_add_slips(hx711_bank_t *b, int chip, int n);
/* Close the burst in progress, if SCK has been idle long enough (for statistics). */
void hx711_flush_burst(hx711_bank_t *b);

#endif
