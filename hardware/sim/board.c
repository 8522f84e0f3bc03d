/* The simulated Robopatient board: the real firmware image (ELF) on simavr's ATmega328P, four
 * HX711 models on its pins, UART0 bridged to a pty. The host connects to the pty with pyserial
 * exactly as to a real board.
 *
 *   board [options] firmware.elf
 *
 * Control lines on stdin (and events as JSON lines on stdout): see usage() and README.md. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avr_eeprom.h"
#include "avr_extint.h"
#include "forces.h"
#include "hx711.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "uart_link.h"

/* Pin map (hardware/README.md): DOUT1..4 on PD2..PD5 (Arduino D2..D5), SCK on PD6 (D6). */
static const int kDoutPins[N_CELLS] = {2, 3, 4, 5};
static const int kSckPin = 6;
#define EEPROM_SIZE 1024
#define SERVICE_US 100
#define MCUSR_ADDR 0x54  /* ATmega328P data-space addresses */
#define WDTCSR_ADDR 0x60
#define MCUSR_PORF 0x01
#define MCUSR_EXTRF 0x02
#define MCUSR_WDRF 0x08

static volatile sig_atomic_t g_stop;
static FILE *g_events; /* the real stdout; simavr's own chatter goes to stderr */

typedef struct {
	avr_t *avr;
	uint64_t time_base; /* cycles before the last reset: the board's clock keeps running */
	hx711_bank_t bank;
	uart_link_t link;
	forces_t forces;
	const char *eeprom_path;
	double speed;       /* 1 = real time, 0 = as fast as possible */
	double duration_s;  /* stop after this much simulated time (0: never) */
	int reset_pending;
	uint64_t cycle_at_reset;
	uint8_t reset_flags; /* MCUSR bits to show after a reset we caused */
	void (*core_reset)(avr_t *);
	struct timespec wall_start;
	double wall_offset_s; /* pauses forgiven when the host machine stalled */
	uint64_t resets, lag_resyncs;
	char line[1024];
	size_t line_len;
	int control_closed;
} board_t;

static board_t *g_board; /* for the reset hook, which simavr calls without a parameter */

static double wall_s(const board_t *b)
{
	struct timespec t;
	clock_gettime(CLOCK_MONOTONIC, &t);
	return (t.tv_sec - b->wall_start.tv_sec) + (t.tv_nsec - b->wall_start.tv_nsec) * 1e-9 - b->wall_offset_s;
}

static uint64_t cycles(const board_t *b) { return b->time_base + b->avr->cycle; }
static double sim_s(const board_t *b) { return cycles(b) / (double)b->avr->frequency; }

static void event(const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	vfprintf(g_events, fmt, ap);
	va_end(ap);
	fputc('\n', g_events);
	fflush(g_events);
}

/* A string for a JSON event: quotes, backslashes and control characters escaped. */
static const char *json_str(const char *in, char *out, size_t cap)
{
	size_t o = 0;
	for (; *in && o + 7 < cap; in++) {
		unsigned char c = (unsigned char)*in;
		if (c == '"' || c == '\\')
			o += snprintf(out + o, cap - o, "\\%c", c);
		else if (c < 0x20)
			o += snprintf(out + o, cap - o, "\\u%04x", c);
		else
			out[o++] = (char)c;
	}
	out[o] = 0;
	return out;
}

static void error_event(const char *message)
{
	char esc[1400];
	event("{\"event\":\"error\",\"message\":\"%s\"}", json_str(message, esc, sizeof esc));
}

static void print_stats(board_t *b, const char *kind)
{
	hx711_bank_t *k = &b->bank;
	hx711_flush_burst(k);
	double f = b->avr->frequency;
	double mean = k->bursts ? (double)k->burst_cycles_sum / k->bursts : 0;
	char chips[1024];
	int n = 0;
	for (int i = 0; i < N_CELLS; i++) {
		hx711_chip_t *c = &k->chip[i];
		n += snprintf(chips + n, sizeof chips - n,
		              "%s{\"conversions\":%llu,\"reads\":%llu,\"overwritten\":%llu,\"lost_mid_read\":%llu,"
		              "\"rate_hz\":%.4f,\"dead\":%d,\"saturate\":%d,\"slipped\":%llu}",
		              i ? "," : "", (unsigned long long)c->conversions, (unsigned long long)c->reads,
		              (unsigned long long)c->overwritten, (unsigned long long)c->lost_mid_read, f / c->period,
		              c->dead, c->saturate, (unsigned long long)c->slipped);
	}
	event("{\"event\":\"%s\",\"sim_s\":%.6f,\"wall_s\":%.3f,\"cycles\":%llu,\"resets\":%llu,"
	      "\"bursts\":%llu,\"burst_cycles_min\":%llu,\"burst_cycles_max\":%llu,\"burst_cycles_mean\":%.1f,"
	      "\"burst_us_mean\":%.2f,\"bursts_not_25_pulses\":%llu,\"sck_high_max_cycles\":%llu,"
	      "\"sck_high_max_us\":%.3f,\"power_downs\":%llu,\"chips\":[%s],"
	      "\"uart\":{\"tx_bytes\":%llu,\"tx_dropped\":%llu,\"tx_corrupted\":%llu,\"rx_bytes\":%llu,"
	      "\"rx_injected\":%llu,\"xoff_events\":%llu,\"reader\":%d},\"lag_resyncs\":%llu,\"wdtcsr\":%u}",
	      kind, sim_s(b), wall_s(b), (unsigned long long)cycles(b), (unsigned long long)b->resets,
	      (unsigned long long)k->bursts, (unsigned long long)k->burst_cycles_min,
	      (unsigned long long)k->burst_cycles_max, mean, mean / f * 1e6, (unsigned long long)k->bursts_not_25,
	      (unsigned long long)k->sck_high_max, k->sck_high_max / f * 1e6, (unsigned long long)k->power_downs,
	      chips, (unsigned long long)b->link.tx_bytes, (unsigned long long)b->link.tx_dropped,
	      (unsigned long long)b->link.tx_corrupted, (unsigned long long)b->link.rx_bytes,
	      (unsigned long long)b->link.rx_injected, (unsigned long long)b->link.xoff_events, b->link.reader,
	      (unsigned long long)b->lag_resyncs, b->avr->data[WDTCSR_ADDR]);
}

/* --------------------------------------------------------------------------- EEPROM file */

static uint8_t *eeprom_mem(board_t *b)
{
	avr_eeprom_desc_t d = {.ee = NULL, .offset = 0, .size = 0};
	avr_ioctl(b->avr, AVR_IOCTL_EEPROM_GET, &d);
	return d.ee;
}

static int eeprom_load(board_t *b)
{
	FILE *f = fopen(b->eeprom_path, "rb");
	if (!f)
		return errno == ENOENT ? 0 : -1; /* a new board: blank EEPROM */
	size_t n = fread(eeprom_mem(b), 1, EEPROM_SIZE, f);
	fclose(f);
	return n == EEPROM_SIZE ? 0 : -1;
}

static void eeprom_save(board_t *b)
{
	if (!b->eeprom_path)
		return;
	char tmp[600];
	snprintf(tmp, sizeof tmp, "%s.tmp", b->eeprom_path);
	FILE *f = fopen(tmp, "wb");
	if (!f || fwrite(eeprom_mem(b), 1, EEPROM_SIZE, f) != EEPROM_SIZE || fclose(f)) {
		fprintf(stderr, "board: cannot write %s\n", tmp);
		return;
	}
	rename(tmp, b->eeprom_path); /* a crash mid-save keeps the old contents */
}

/* DOUT1 and DOUT2 sit on PD2/PD3, which are also INT0/INT1. In its reset state (low-level
 * trigger) simavr polls a low INT pin every cycle even with the interrupt disabled, which makes
 * the simulation several times slower. The firmware does not use INT0/INT1: poll edges only. */
static void quiet_extint(avr_t *avr)
{
	avr_extint_set_strict_lvl_trig(avr, 0, 0);
	avr_extint_set_strict_lvl_trig(avr, 1, 0);
}

/* --------------------------------------------------------------------------- resets */

static void reset_hook(avr_t *avr)
{
	/* Called inside avr_reset() (by the watchdog or by us). The cycle timers are dropped and
	 * simavr may restart avr->cycle at 0; the rest is done after the instruction returns. */
	board_t *b = g_board;
	if (b->core_reset)
		b->core_reset(avr);
	b->cycle_at_reset = avr->cycle;
	b->reset_pending = 1;
	b->resets++;
}

static void after_reset(board_t *b)
{
	b->reset_pending = 0;
	quiet_extint(b->avr);
	/* Some simavr versions restart avr->cycle at 0 on reset: keep the board's clock running. */
	if (b->avr->cycle < b->cycle_at_reset)
		b->time_base += b->cycle_at_reset;
	hx711_rearm(&b->bank);
	uart_link_rearm(&b->link);
	/* The reset cause, as the firmware reads it from MCUSR: ours (the reset pin), or else the
	 * watchdog, the only other source of resets here (if simavr did not set it itself). */
	uint8_t *mcusr = &b->avr->data[MCUSR_ADDR];
	if (b->reset_flags)
		*mcusr |= b->reset_flags;
	else if (!*mcusr)
		*mcusr = MCUSR_WDRF;
	b->reset_flags = 0;
	event("{\"event\":\"reset\",\"sim_s\":%.6f,\"mcusr\":%d}", sim_s(b), *mcusr);
}

/* --------------------------------------------------------------------------- control input */

static int parse_chip(const char *arg)
{
	int k = atoi(arg);
	return k >= 1 && k <= N_CELLS ? k - 1 : -1;
}

static void command(board_t *b, char *line)
{
	if (!strncmp(line, "play ", 5)) { /* the rest of the line is the path (it may hold spaces) */
		char err[700];
		char *path = line + 5;
		path[strcspn(path, "\r\n")] = 0;
		if (forces_load(&b->forces, path, err, sizeof err)) {
			error_event(err);
			return;
		}
		forces_play(&b->forces, sim_s(b));
		event("{\"event\":\"ok\",\"command\":\"play\",\"sim_s\":%.6f}", sim_s(b));
		return;
	}
	char *argv[8];
	int argc = 0;
	for (char *tok = strtok(line, " \t\r\n"); tok && argc < 8; tok = strtok(NULL, " \t\r\n"))
		argv[argc++] = tok;
	if (!argc)
		return;
	const char *cmd = argv[0];
	int chip = argc > 1 ? parse_chip(argv[1]) : -1;
	if (!strcmp(cmd, "force") && argc == 5) {
		double f[N_CELLS];
		for (int i = 0; i < N_CELLS; i++)
			f[i] = atof(argv[1 + i]);
		forces_set_live(&b->forces, f);
	} else if ((!strcmp(cmd, "dead") || !strcmp(cmd, "alive")) && chip >= 0) {
		hx711_set_dead(&b->bank, chip, !strcmp(cmd, "dead"));
	} else if ((!strcmp(cmd, "saturate") || !strcmp(cmd, "unsaturate")) && chip >= 0) {
		hx711_set_saturate(&b->bank, chip, !strcmp(cmd, "saturate"));
	} else if (!strcmp(cmd, "slip") && chip >= 0) {
		hx711_add_slips(&b->bank, chip, argc > 2 ? atoi(argv[2]) : 1);
	} else if (!strcmp(cmd, "noise-rx") && argc == 2) {
		uart_link_inject(&b->link, atoi(argv[1]));
	} else if (!strcmp(cmd, "corrupt-tx") && argc == 2) {
		b->link.corrupt_next += (uint32_t)atoi(argv[1]);
	} else if (!strcmp(cmd, "reset")) {
		b->reset_flags = MCUSR_EXTRF; /* the reset pin */
		avr_reset(b->avr);
		after_reset(b);
	} else if (!strcmp(cmd, "stats")) {
		print_stats(b, "stats");
		return;
	} else if (!strcmp(cmd, "quit")) {
		g_stop = 1;
	} else {
		char msg[300];
		snprintf(msg, sizeof msg, "unknown command: %s", cmd);
		error_event(msg);
		return;
	}
	event("{\"event\":\"ok\",\"command\":\"%s\",\"sim_s\":%.6f}", cmd, sim_s(b));
}

static void read_control(board_t *b)
{
	if (b->control_closed)
		return;
	struct pollfd p = {.fd = 0, .events = POLLIN};
	if (poll(&p, 1, 0) <= 0 || !(p.revents & (POLLIN | POLLHUP)))
		return;
	char buf[512];
	ssize_t n = read(0, buf, sizeof buf);
	if (n <= 0) {
		b->control_closed = 1; /* EOF: no more control lines; the board keeps running */
		return;
	}
	for (ssize_t i = 0; i < n; i++) {
		if (buf[i] == '\n') {
			b->line[b->line_len] = 0;
			command(b, b->line);
			b->line_len = 0;
		} else if (b->line_len + 1 < sizeof b->line) {
			b->line[b->line_len++] = buf[i];
		}
	}
}

/* --------------------------------------------------------------------------- real time */

static void throttle(board_t *b)
{
	if (b->speed <= 0)
		return;
	double ahead = sim_s(b) / b->speed - wall_s(b);
	if (ahead > 0.001) {
		struct timespec ts = {.tv_sec = 0, .tv_nsec = (long)((ahead < 0.02 ? ahead : 0.02) * 1e9)};
		nanosleep(&ts, NULL);
	} else if (ahead < -0.5) {
		/* The machine stalled: catch up gently (no burst of queued time), and say so. */
		b->wall_offset_s -= ahead + 0.05;
		b->lag_resyncs++;
	}
}

/* --------------------------------------------------------------------------- main */

static void no_sleep(avr_t *avr, avr_cycle_count_t how_long)
{
	/* simavr would usleep() through AVR sleep; time is kept by throttle() instead */
	(void)avr;
	(void)how_long;
}

static void quiet_logger(avr_t *avr, const int level, const char *fmt, va_list ap)
{
	(void)avr;
	if (level <= LOG_WARNING)
		vfprintf(stderr, fmt, ap);
}

static int parse_list(const char *s, double *out, int n)
{
	char *end;
	for (int i = 0; i < n; i++) {
		out[i] = strtod(s, &end);
		if (end == s)
			return -1;
		s = end;
		if (i < n - 1) {
			if (*s != ',')
				return -1;
			s++;
		}
	}
	return *s ? -1 : 0;
}

static void usage(void)
{
	fprintf(stderr,
	        "usage: board [options] firmware.elf\n"
	        "  --pty-link PATH     symlink to the board's serial port (a pty)\n"
	        "  --speed S           'realtime' (default), 'max', or a factor (2 = twice real time)\n"
	        "  --duration S        stop after S seconds of simulated time\n"
	        "  --script FILE       force script, lines 't F1 F2 F3 F4' (s, N), played from t=0\n"
	        "  --eeprom FILE       EEPROM contents, loaded at start and saved at exit (a power cycle)\n"
	        "  --board-id N        board id written to a blank EEPROM\n"
	        "  --rate HZ           HX711 conversion rate (80)\n"
	        "  --ppm a,b,c,d       clock error of each chip, ppm (-150,420,-380,90)\n"
	        "  --offsets a,b,c,d   counts at zero force (8300,-12100,5400,-2700)\n"
	        "  --counts-per-n a,b,c,d  (2180,2240,2205,2195)\n"
	        "  --noise-n X         noise per cell, N (1 sigma, 0.02)\n"
	        "  --seed N            noise and fault seed (1)\n"
	        "  --dead K            chip K (1..4) does not answer from the start\n"
	        "stdin: force F1 F2 F3 F4 | play FILE | dead K | alive K | saturate K | unsaturate K | slip K [N] |\n"
	        "       noise-rx N | corrupt-tx N | reset | stats | quit\n");
}

static void on_signal(int sig)
{
	(void)sig;
	g_stop = 1;
}

int main(int argc, char **argv)
{
	/* Events go to the real stdout; everything else that prints (simavr) goes to stderr. */
	int events_fd = dup(1);
	dup2(2, 1);
	g_events = fdopen(events_fd, "w");
	avr_global_logger_set(quiet_logger);

	static board_t board;
	board_t *b = &board;
	g_board = b;
	b->speed = 1.0;
	const char *pty_link = NULL, *script = NULL;
	long long board_id = -1;
	uint64_t seed = 1;
	int dead_at_start[N_CELLS] = {0};
	hx711_config_t hc = {.rate_hz = 80.0,
	                     .ppm = {-150, 420, -380, 90},
	                     .offset = {8300, -12100, 5400, -2700},
	                     .counts_per_n = {2180, 2240, 2205, 2195},
	                     .noise_n = 0.02};
	static const struct option opts[] = {
	    {"pty-link", required_argument, 0, 'p'}, {"speed", required_argument, 0, 's'},
	    {"duration", required_argument, 0, 'd'}, {"script", required_argument, 0, 'f'},
	    {"eeprom", required_argument, 0, 'e'},   {"board-id", required_argument, 0, 'i'},
	    {"rate", required_argument, 0, 'r'},     {"ppm", required_argument, 0, 'P'},
	    {"offsets", required_argument, 0, 'o'},  {"counts-per-n", required_argument, 0, 'c'},
	    {"noise-n", required_argument, 0, 'n'},  {"seed", required_argument, 0, 'S'},
	    {"dead", required_argument, 0, 'D'},     {"help", no_argument, 0, 'h'},
	    {0, 0, 0, 0}};
	int opt;
	double list[N_CELLS];
	while ((opt = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		switch (opt) {
		case 'p': pty_link = optarg; break;
		case 's':
			if (!strcmp(optarg, "max"))
				b->speed = 0;
			else if (!strcmp(optarg, "realtime"))
				b->speed = 1;
			else if ((b->speed = atof(optarg)) <= 0) {
				fprintf(stderr, "board: --speed takes realtime, max or a positive factor\n");
				return 2;
			}
			break;
		case 'd': b->duration_s = atof(optarg); break;
		case 'f': script = optarg; break;
		case 'e': b->eeprom_path = optarg; break;
		case 'i': board_id = strtoll(optarg, NULL, 0); break;
		case 'r': hc.rate_hz = atof(optarg); break;
		case 'n': hc.noise_n = atof(optarg); break;
		case 'S': seed = strtoull(optarg, NULL, 0); break;
		case 'D': {
			int k = parse_chip(optarg);
			if (k < 0) {
				fprintf(stderr, "board: --dead takes a chip number 1..4\n");
				return 2;
			}
			dead_at_start[k] = 1;
			break;
		}
		case 'P': case 'o': case 'c':
			if (parse_list(optarg, list, N_CELLS)) {
				fprintf(stderr, "board: --%s takes four comma-separated numbers\n",
				        opt == 'P' ? "ppm" : opt == 'o' ? "offsets" : "counts-per-n");
				return 2;
			}
			for (int i = 0; i < N_CELLS; i++) {
				if (opt == 'P') hc.ppm[i] = list[i];
				else if (opt == 'o') hc.offset[i] = (int32_t)list[i];
				else hc.counts_per_n[i] = list[i];
			}
			break;
		default: usage(); return opt == 'h' ? 0 : 2;
		}
	}
	if (optind != argc - 1 || hc.rate_hz <= 0) {
		usage();
		return 2;
	}
	hc.seed = seed;
	const char *elf = argv[optind];

	elf_firmware_t fw;
	memset(&fw, 0, sizeof fw);
	if (elf_read_firmware(elf, &fw)) {
		fprintf(stderr, "board: cannot read firmware %s\n", elf);
		return 1;
	}
	b->avr = avr_make_mcu_by_name("atmega328p");
	if (!b->avr) {
		fprintf(stderr, "board: simavr has no atmega328p\n");
		return 1;
	}
	avr_init(b->avr);
	b->avr->frequency = 16000000;
	b->avr->vcc = b->avr->avcc = b->avr->aref = 5000; /* mV: a USB-powered Nano */
	avr_load_firmware(b->avr, &fw);
	b->avr->frequency = 16000000; /* the ELF carries no .mmcu section */
	b->avr->sleep = no_sleep;
	quiet_extint(b->avr);
	b->core_reset = b->avr->reset;
	b->avr->reset = reset_hook;
	b->avr->data[MCUSR_ADDR] = MCUSR_PORF;

	if (b->eeprom_path && eeprom_load(b)) {
		fprintf(stderr, "board: cannot read EEPROM file %s\n", b->eeprom_path);
		return 1;
	}
	uint8_t *ee = eeprom_mem(b);
	if (board_id >= 0 && ee[0] == 0xFF && ee[1] == 0xFF && ee[2] == 0xFF && ee[3] == 0xFF)
		for (int i = 0; i < 4; i++)
			ee[i] = (uint8_t)(board_id >> (8 * i));

	if (script) {
		char err[600];
		if (forces_load(&b->forces, script, err, sizeof err)) {
			fprintf(stderr, "board: %s\n", err);
			return 2;
		}
		forces_play(&b->forces, 0.0);
	}
	hx711_attach(&b->bank, b->avr, &b->time_base, &b->forces, &hc, 'D', kDoutPins, kSckPin);
	for (int k = 0; k < N_CELLS; k++)
		if (dead_at_start[k])
			hx711_set_dead(&b->bank, k, 1);
	if (uart_link_open(&b->link, b->avr, pty_link, seed)) {
		fprintf(stderr, "board: cannot create the pty: %s\n", strerror(errno));
		return 1;
	}

	signal(SIGINT, on_signal);
	signal(SIGTERM, on_signal);
	signal(SIGPIPE, SIG_IGN);
	clock_gettime(CLOCK_MONOTONIC, &b->wall_start);
	char esc_link[1100], esc_elf[1100];
	event("{\"event\":\"ready\",\"pty\":\"%s\",\"link\":\"%s\",\"speed\":%g,\"firmware\":\"%s\"}",
	      b->link.slave, json_str(pty_link ? pty_link : "", esc_link, sizeof esc_link), b->speed,
	      json_str(elf, esc_elf, sizeof esc_elf));

	uint64_t service_cycles = (uint64_t)SERVICE_US * b->avr->frequency / 1000000;
	uint64_t next_service = 0;
	int state = cpu_Running;
	while (!g_stop) {
		state = avr_run(b->avr);
		if (b->reset_pending)
			after_reset(b);
		if (state == cpu_Done || state == cpu_Crashed)
			break;
		if (cycles(b) >= next_service) {
			next_service = cycles(b) + service_cycles;
			uart_link_service(&b->link);
			read_control(b);
			throttle(b);
			if (b->duration_s > 0 && sim_s(b) >= b->duration_s)
				break;
		}
	}
	if (state == cpu_Crashed)
		event("{\"event\":\"crashed\",\"sim_s\":%.6f,\"pc\":%u}", sim_s(b), b->avr->pc);
	print_stats(b, "exit");
	eeprom_save(b);
	uart_link_close(&b->link);
	return state == cpu_Crashed ? 1 : 0;
}
