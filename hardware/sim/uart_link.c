#define _GNU_SOURCE
#include "uart_link.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_uart.h"
#include "sim_cycle_timers.h"
#include "sim_irq.h"

#define BYTE_US 24 /* a little slower than simavr's own UART byte time, so its queue stays short */
#define READER_GRACE_S 0.02

static double wall_now(void)
{
	struct timespec t;
	clock_gettime(CLOCK_MONOTONIC, &t);
	return t.tv_sec + t.tv_nsec * 1e-9;
}

static uint64_t link_random(uart_link_t *l)
{
	l->rng ^= l->rng >> 12;
	l->rng ^= l->rng << 25;
	l->rng ^= l->rng >> 27;
	return l->rng * 2685821657736338717ULL;
}

static size_t rx_used(const uart_link_t *l) { return l->rx_head - l->rx_tail; }

static avr_cycle_count_t feed_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
	uart_link_t *l = param;
	uint64_t byte_cycles = (uint64_t)BYTE_US * avr->frequency / 1000000;
	if (rx_used(l) == 0)
		return 0;
	if (!l->xoff) {
		uint8_t b = l->rx[l->rx_tail++ % LINK_RX_CAP];
		avr_raise_irq(l->irq_input, b);
	}
	return rx_used(l) ? when + byte_cycles : 0;
}

static void start_feeding(uart_link_t *l)
{
	if (rx_used(l) && !avr_cycle_timer_status(l->avr, feed_timer, l))
		avr_cycle_timer_register_usec(l->avr, BYTE_US, feed_timer, l);
}

static void xoff_changed(struct avr_irq_t *irq, uint32_t value, void *param)
{
	uart_link_t *l = param;
	(void)irq;
	if (value && !l->xoff)
		l->xoff_events++;
	l->xoff = value != 0;
}

static void xon_changed(struct avr_irq_t *irq, uint32_t value, void *param)
{
	uart_link_t *l = param;
	(void)irq;
	if (value)
		l->xoff = 0;
}

static void tx_drop_frame(uart_link_t *l)
{
	/* keep only complete frames; resume after the next delimiter */
	l->tx_dropped += l->tx_len - l->tx_last_frame_end;
	l->tx_len = l->tx_last_frame_end;
	l->synced = 0;
}

static void board_sent(struct avr_irq_t *irq, uint32_t value, void *param)
{
	uart_link_t *l = param;
	(void)irq;
	uint8_t b = value & 0xFF;
	l->tx_bytes++;
	l->board_between_frames = b == 0;
	if (l->corrupt_next) {
		l->corrupt_next--;
		b ^= (uint8_t)(1u << (link_random(l) % 8));
		l->tx_corrupted++;
	}
	if (!l->reader || !l->synced) {
		l->tx_dropped++;
		if (l->reader && b == 0 && wall_now() - l->reader_since >= READER_GRACE_S)
			l->synced = 1; /* the next frame starts clean */
		return;
	}
	if (l->tx_len == LINK_TX_CAP) {
		tx_drop_frame(l);
		l->tx_dropped++;
		return;
	}
	l->tx[l->tx_len++] = b;
	if (b == 0)
		l->tx_last_frame_end = l->tx_len;
}

int uart_link_open(uart_link_t *l, avr_t *avr, const char *link_path, uint64_t seed)
{
	memset(l, 0, sizeof *l);
	l->avr = avr;
	l->board_between_frames = 1;
	l->rng = seed * 0xD1B54A32D192ED03ULL + 7;
	l->master = posix_openpt(O_RDWR | O_NOCTTY);
	if (l->master < 0 || grantpt(l->master) || unlockpt(l->master))
		return -1;
	if (ptsname_r(l->master, l->slave, sizeof l->slave))
		return -1;
	/* Raw mode on the line discipline, before any host opens it: no echo (the board would read
	 * its own output back), no CR/LF translation, no XON/XOFF characters, 8-bit clean. */
	int s = open(l->slave, O_RDWR | O_NOCTTY);
	if (s < 0)
		return -1;
	struct termios tio;
	tcgetattr(s, &tio);
	cfmakeraw(&tio);
	tcsetattr(s, TCSANOW, &tio);
	close(s);
	fcntl(l->master, F_SETFL, fcntl(l->master, F_GETFL) | O_NONBLOCK);
	if (link_path && *link_path) {
		snprintf(l->link_path, sizeof l->link_path, "%s", link_path);
		unlink(link_path);
		if (symlink(l->slave, link_path))
			return -1;
	}

	/* simavr's UART would print what it sends to stdout and sleep while polled: not for a pty. */
	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
	flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
	l->irq_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), board_sent, l);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), xoff_changed, l);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), xon_changed, l);
	return 0;
}

void uart_link_service(uart_link_t *l)
{
	struct pollfd p = {.fd = l->master, .events = POLLIN | POLLOUT};
	if (poll(&p, 1, 0) < 0)
		return;
	int reader = !(p.revents & POLLHUP);
	if (!reader && l->reader) {
		/* the host closed the port: what it did not read is gone */
		l->tx_dropped += l->tx_len;
		l->tx_len = l->tx_last_frame_end = 0;
		l->synced = 0;
	}
	if (reader && !l->reader) {
		l->reader_since = wall_now();
		l->synced = 0;
	}
	l->reader = reader;
	if (!reader)
		return;
	if (!l->synced && wall_now() - l->reader_since < READER_GRACE_S)
		return; /* host bytes wait in the pty meanwhile */
	if (!l->synced && l->board_between_frames)
		l->synced = 1; /* else board_sent() syncs at the next delimiter */
	if (p.revents & POLLIN) {
		uint8_t buf[512];
		size_t room = LINK_RX_CAP - rx_used(l);
		ssize_t n = read(l->master, buf, room < sizeof buf ? room : sizeof buf);
		for (ssize_t i = 0; i < n; i++)
			l->rx[l->rx_head++ % LINK_RX_CAP] = buf[i];
		if (n > 0) {
			l->rx_bytes += n;
			start_feeding(l);
		}
	}
	if (l->tx_len && (p.revents & POLLOUT)) {
		ssize_t n = write(l->master, l->tx, l->tx_len);
		if (n > 0) {
			memmove(l->tx, l->tx + n, l->tx_len - n);
			l->tx_len -= n;
			l->tx_last_frame_end = l->tx_last_frame_end > (size_t)n ? l->tx_last_frame_end - n : 0;
		}
	}
}

void uart_link_inject(uart_link_t *l, int n)
{
	for (int i = 0; i < n && rx_used(l) < LINK_RX_CAP; i++) {
		l->rx[l->rx_head++ % LINK_RX_CAP] = (uint8_t)link_random(l);
		l->rx_injected++;
	}
	start_feeding(l);
}

void uart_link_rearm(uart_link_t *l)
{
	l->xoff = 0;
	start_feeding(l);
}

void uart_link_close(uart_link_t *l)
{
	if (l->link_path[0])
		unlink(l->link_path);
	if (l->master >= 0)
		close(l->master);
}
