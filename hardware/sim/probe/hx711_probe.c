/* A test program for the simulated board's HX711 model (not the product firmware): it drives
 * the chips in ways the firmware never does -- gain 64 and channel B reads, SCK held high past
 * the power-down limit -- and prints what it saw on UART0 (500 kbaud), one line per step:
 *   read <pulses> <count>      one read of chip 1 with that many pulses
 *   powerdown <dout_high 0/1>  DOUT of chip 1 while SCK has been high for 100 us
 *   mcusr <bits>               the reset cause, first line after each start
 *   wake_ms <ms>               time from SCK low again to chip 1 ready (the settling time)
 * then it hangs with the watchdog on (15 ms), so the board resets and it starts over.
 * It starts when it receives a byte. Built with avr-gcc and avr-libc: make -C hardware/sim probe. */
#include <avr/io.h>
#include <avr/wdt.h>
#include <stdint.h>
#include <stdio.h>
#include <util/delay.h>

#define SCK _BV(PD6)
#define DOUT1 _BV(PD2)

static int uart_putc(char c, FILE *f)
{
	(void)f;
	while (!(UCSR0A & _BV(UDRE0)))
		;
	UDR0 = c;
	return 0;
}

static FILE uart = FDEV_SETUP_STREAM(uart_putc, NULL, _FDEV_SETUP_WRITE);

static void wait_ready(void)
{
	while (PIND & DOUT1)
		;
}

static int32_t read_chip1(uint8_t pulses)
{
	uint32_t v = 0;
	for (uint8_t i = 0; i < pulses; i++) {
		PORTD |= SCK;
		_delay_us(1);
		if (i < 24)
			v = (v << 1) | ((PIND & DOUT1) ? 1 : 0);
		PORTD &= ~SCK;
		_delay_us(1);
	}
	return (v & 0x800000UL) ? (int32_t)(v | 0xFF000000UL) : (int32_t)v;
}

int main(void)
{
	uint8_t mcusr = MCUSR;
	MCUSR = 0;
	wdt_disable();
	UCSR0A = _BV(U2X0);
	UBRR0 = 3;
	UCSR0B = _BV(TXEN0) | _BV(RXEN0);
	UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
	stdout = &uart;
	DDRD |= SCK;
	PORTD &= ~SCK;
	while (!(UCSR0A & _BV(RXC0)))
		; /* start when the host says so: nothing is lost before it has the port open */
	(void)UDR0;
	/* A delimiter first, as the firmware sends at boot: a newly opened simulated link forwards
	 * from a frame boundary on (hardware/README.md). */
	uart_putc(0, NULL);
	printf("mcusr %u\n", mcusr);

	/* The pulses of each read choose the next conversion's input: 27 = A/64, 26 = B/32, 25 = A/128. */
	static const uint8_t pulses[] = {27, 26, 25, 25};
	for (uint8_t i = 0; i < sizeof pulses; i++) {
		wait_ready();
		printf("read %u %ld\n", pulses[i], (long)read_chip1(pulses[i]));
	}
	wait_ready();
	PORTD |= SCK;
	_delay_us(100);
	printf("powerdown %u\n", (PIND & DOUT1) ? 1 : 0);
	PORTD &= ~SCK;
	uint16_t ms = 0;
	while (PIND & DOUT1) {
		_delay_us(100);
		ms++;
	}
	printf("wake_ms %u\n", ms / 10);
	while (!(UCSR0A & _BV(TXC0)))
		; /* the last byte is out */
	wdt_enable(WDTO_15MS);
	for (;;)
		; /* hang: the watchdog resets the board */
}
