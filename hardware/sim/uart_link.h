/* UART0 <-> pty bridge, in the simulation thread (no extra thread, so it is deterministic).
 *
 * Host -> board: bytes read from the pty are fed to the UART one per byte time (a wire at
 * 500 kbaud), pausing on the UART's XOFF (its 64-byte input queue is full).
 * Board -> host: bytes go to the pty. Like a USB-serial bridge with no program on the port, the
 * bytes are dropped while no one has the port open, in whole frames (the 0x00 delimiter marks
 * their ends), so a host that opens the port starts at a frame boundary as far as this side can
 * help it. For the first READER_GRACE_S after the host opens the port the link stays quiet both
 * ways: pyserial flushes its input just after opening, and a frame cut by that flush would
 * reach the host as a CRC error. Faults: random bytes injected into the board's input, bit flips
 * in its output. */
#ifndef UART_LINK_H
#define UART_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "sim_avr.h"

#define LINK_TX_CAP 65536
#define LINK_RX_CAP 4096

typedef struct {
	avr_t *avr;
	int master;
	char slave[128];
	char link_path[512];
	avr_irq_t *irq_input;
	/* board -> host */
	uint8_t tx[LINK_TX_CAP];
	size_t tx_len, tx_last_frame_end;
	int reader, synced;
	double reader_since;      /* wall time the host opened the port */
	int board_between_frames; /* the last byte the board sent was a delimiter (or none yet) */
	uint32_t corrupt_next;      /* flip one bit in each of the next N bytes */
	/* host -> board */
	uint8_t rx[LINK_RX_CAP];
	size_t rx_head, rx_tail;
	int xoff;
	uint64_t rng;
	/* statistics */
	uint64_t tx_bytes, tx_dropped, tx_corrupted, rx_bytes, rx_injected, xoff_events;
} uart_link_t;

/* Open the pty (raw mode) and, if link_path is set, a symlink to it. Returns 0 or -1 (errno). */
int uart_link_open(uart_link_t *l, avr_t *avr, const char *link_path, uint64_t seed);
/* Poll the pty: read host bytes, write board bytes. Call often (every ~100 us of sim time). */
void uart_link_service(uart_link_t *l);
/* Random bytes into the board's receive line. */
void uart_link_inject(uart_link_t *l, int n);
/* After an AVR reset (cycle timers are gone). */
void uart_link_rearm(uart_link_t *l);
void uart_link_close(uart_link_t *l);

#endif
