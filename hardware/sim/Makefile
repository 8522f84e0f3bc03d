# The simulated board: a C program on libsimavr (Debian simavr, libsimavr-dev, libelf-dev).
#   make -C hardware/sim        ->  hardware/sim/build/board
#   make -C hardware/sim probe  ->  build/hx711_probe.elf, a test program for the HX711 model
CC ?= cc
PKGS := simavr
CFLAGS ?= -O2 -g
CFLAGS += -std=gnu11 -Wall -Wextra -Werror $(shell pkg-config --cflags $(PKGS))
LDLIBS := $(shell pkg-config --libs $(PKGS)) -lelf -lm

SRC := board.c hx711.c forces.c uart_link.c
OBJ := $(patsubst %.c,build/%.o,$(SRC))

build/board: $(OBJ)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

build/%.o: %.c $(wildcard *.h) Makefile
	@mkdir -p build
	$(CC) $(CFLAGS) -c $< -o $@

# The HX711 model's test program (avr-gcc, avr-libc).
build/hx711_probe.elf: probe/hx711_probe.c Makefile
	@mkdir -p build
	avr-gcc -mmcu=atmega328p -DF_CPU=16000000UL -Os -Wall -Wextra -Werror -o $@ $<

.PHONY: clean probe
probe: build/hx711_probe.elf

clean:
	rm -rf build
