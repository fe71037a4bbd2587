/*
 * The Visarm test harness: the firmware's ELF on a simulated ATmega328P (simavr), with
 *
 * - its UART on a pseudo-terminal: the slave's path is the first line on stdout; bytes reach the
 *   AVR at the wire's pace (10 bit times each at 115200 baud), never faster;
 * - DTR reset on open: the AVR resets (EXTRF) whenever a client opens the pty after nobody had it
 *   open, as an Uno's USB serial does (there is no bootloader: the sketch starts at once);
 * - a brownout on SIGUSR1: the AVR resets with BORF set;
 * - a PCA9685 on the TWI bus at 0x40 (unless --no-pca): registers, auto-increment, the 50 Hz
 *   prescaler; every update of the outputs (on the I2C stop) is logged with its AVR time;
 * - real-time pacing: simulated time follows the wall clock (times --time-scale), at most
 *   SLICE_US behind it while nothing comes from the host, and never runs
 *   ahead of it; when the harness falls behind (a loaded machine) by more than LAG_MS it drops
 *   the lag instead of racing to catch up, so the firmware never looks faster than it is.
 *
 * The event log on stderr, one line each, times in AVR microseconds since power-on:
 *   boot <t_us> <power-on|external|brown-out>
 *   rx <t_us> <line>            a line delivered to the AVR (time of its terminator)
 *   tx <t_us> <line>            a line the AVR sent (time of its last byte)
 *   pwm <t_us> c0 c1 c2 c3 c4 c5   the PCA9685's pulse widths (counts of 4096) after an update
 *   pca <t_us> prescale <n> | pca <t_us> sleep <0|1>
 *   open <t_us> | close <t_us> | lag <t_us> <ms dropped>
 *   mark <t_us>                 on SIGUSR2: everything before it is in the log
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_twi.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

#define MCU "atmega328p"
#define F_CPU 16000000UL
#define BAUD 115200UL
#define BYTE_CYCLES (F_CPU * 10UL / BAUD) /* one 8N1 byte on the wire, cycles */
#define LAG_MS 10                         /* behind the wall clock by more: drop the lag, ms */
#define SLICE_US 4000                     /* waited for host bytes between runs up to the wall clock, us */
#define PCA_ADDR 0x40                     /* the PCA9685's 7-bit address */
#define PCA_CHANNELS 6                    /* channels logged */

static avr_t *avr;
static volatile sig_atomic_t brownout_requested;
static volatile sig_atomic_t mark_requested;
static uint64_t cycle_base; /* cycles before the last reset, so that time never goes back */

static uint64_t now_cycles(void) { return cycle_base + avr->cycle; }
static double now_us(void) { return now_cycles() * 1e6 / F_CPU; }

/* ---- the UART on the pty ---- */

static int master = -1;
static int connected;
static uint8_t rxq[4096]; /* bytes from the host waiting for the wire */
static size_t rxq_head, rxq_len;
static char rx_line[256];
static size_t rx_line_len;
static char tx_line[256];
static size_t tx_line_len;
static uint8_t txq[4096]; /* bytes for the host the pty did not take yet */
static size_t txq_len;
static avr_irq_t *uart_in;

static void flush_tx(void) {
	while (txq_len > 0 && connected) {
		ssize_t n = write(master, txq, txq_len);
		if (n <= 0) break;
		memmove(txq, txq + n, txq_len - (size_t)n);
		txq_len -= (size_t)n;
	}
}

static void uart_out_hook(avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)param;
	uint8_t c = (uint8_t)value;
	if (connected && txq_len < sizeof txq) txq[txq_len++] = c;
	if (c == '\n') {
		while (tx_line_len > 0 && tx_line[tx_line_len - 1] == '\r') tx_line_len--;
		fprintf(stderr, "tx %.0f %.*s\n", now_us(), (int)tx_line_len, tx_line);
		tx_line_len = 0;
	} else if (tx_line_len < sizeof tx_line) {
		tx_line[tx_line_len++] = (char)c;
	}
}

static int wire_busy; /* the byte timer runs (only while there are bytes to send) */

/* One byte per byte-time from the queue onto the AVR's RX pin. */
static avr_cycle_count_t wire_tick(avr_t *a, avr_cycle_count_t when, void *param) {
	(void)a;
	(void)param;
	if (rxq_len == 0) {
		wire_busy = 0;
		return 0;
	}
	{
		uint8_t c = rxq[rxq_head];
		rxq_head = (rxq_head + 1) % sizeof rxq;
		rxq_len--;
		avr_raise_irq(uart_in, c);
		if (c == '\n' || c == '\r') {
			if (rx_line_len > 0) fprintf(stderr, "rx %.0f %.*s\n", now_us(), (int)rx_line_len, rx_line);
			rx_line_len = 0;
		} else if (rx_line_len < sizeof rx_line) {
			rx_line[rx_line_len++] = (char)c;
		}
	}
	return when + BYTE_CYCLES;
}

static void queue_rx(const uint8_t *b, size_t n) {
	for (size_t i = 0; i < n && rxq_len < sizeof rxq; i++) {
		rxq[(rxq_head + rxq_len) % sizeof rxq] = b[i];
		rxq_len++;
	}
	if (rxq_len > 0 && !wire_busy) {
		wire_busy = 1;
		avr_cycle_timer_register(avr, BYTE_CYCLES, wire_tick, NULL);
	}
}

/* ---- the PCA9685 on the TWI bus ---- */

static struct {
	avr_irq_t *irq;
	uint8_t regs[256];
	uint8_t reg;
	int selected;    /* addressed for writing */
	int index;       /* bytes written in this transfer */
	int dirty;
	uint16_t last[PCA_CHANNELS];
	int logged;
	uint8_t prescale_logged;
	int sleep_logged;
} pca;

static uint16_t pca_width(int ch) {
	const uint8_t *r = pca.regs + 0x06 + 4 * ch;
	if (r[3] & 0x10) return 0;    /* full off */
	if (r[1] & 0x10) return 4096; /* full on */
	uint16_t on = (uint16_t)(r[0] | ((r[1] & 0x0F) << 8));
	uint16_t off = (uint16_t)(r[2] | ((r[3] & 0x0F) << 8));
	return (uint16_t)((off - on) & 0x0FFF);
}

static void pca_publish(void) {
	double t = now_us();
	if (pca.regs[0xFE] != pca.prescale_logged) {
		pca.prescale_logged = pca.regs[0xFE];
		fprintf(stderr, "pca %.0f prescale %u\n", t, pca.prescale_logged);
	}
	int sleep = (pca.regs[0x00] & 0x10) != 0;
	if (sleep != pca.sleep_logged) {
		pca.sleep_logged = sleep;
		fprintf(stderr, "pca %.0f sleep %d\n", t, sleep);
	}
	uint16_t w[PCA_CHANNELS];
	int changed = !pca.logged;
	for (int ch = 0; ch < PCA_CHANNELS; ch++) {
		w[ch] = sleep ? 0 : pca_width(ch);
		if (w[ch] != pca.last[ch]) changed = 1;
	}
	if (!changed) return;
	memcpy(pca.last, w, sizeof w);
	pca.logged = 1;
	fprintf(stderr, "pwm %.0f %u %u %u %u %u %u\n", t, w[0], w[1], w[2], w[3], w[4], w[5]);
}

static void pca_hook(avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)param;
	avr_twi_msg_irq_t v;
	v.u.v = value;
	if (v.u.twi.msg & TWI_COND_STOP) {
		/* MODE2.OCH = 0: the outputs change on the stop */
		if (pca.selected && pca.dirty) pca_publish();
		pca.selected = 0;
		pca.dirty = 0;
	}
	if (v.u.twi.msg & TWI_COND_START) {
		pca.selected = 0;
		pca.index = 0;
		if ((v.u.twi.addr >> 1) == PCA_ADDR) {
			pca.selected = 1;
			avr_raise_irq(pca.irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
		}
	}
	if (!pca.selected) return;
	if (v.u.twi.msg & TWI_COND_WRITE) {
		avr_raise_irq(pca.irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
		if (pca.index == 0) {
			pca.reg = v.u.twi.data;
		} else {
			uint8_t r = pca.reg;
			/* PRE_SCALE is writable only while the oscillator sleeps */
			if (r != 0xFE || (pca.regs[0x00] & 0x10)) pca.regs[r] = v.u.twi.data;
			if (r == 0x00) pca.regs[0x00] &= 0x7F; /* RESTART reads back 0 once done */
			pca.dirty = 1;
			if (pca.regs[0x00] & 0x20) {
				/* auto-increment: 0x00..0x45 wraps to 0 (ALL_LED and PRE_SCALE are not reached) */
				pca.reg = r >= 0x45 && r < 0xFA ? 0 : (uint8_t)(r + 1);
			}
		}
		pca.index++;
	}
	if (v.u.twi.msg & TWI_COND_READ) {
		avr_raise_irq(pca.irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_READ, v.u.twi.addr, pca.regs[pca.reg]));
		if (pca.regs[0x00] & 0x20) pca.reg++;
	}
}

static void pca_attach(void) {
	static const char *names[2] = {"8<pca.in", "32>pca.out"};
	memset(pca.regs, 0, sizeof pca.regs);
	pca.regs[0x00] = 0x11; /* power-on: SLEEP | ALLCALL */
	pca.regs[0x01] = 0x04;
	pca.regs[0xFE] = 0x1E; /* power-on prescale: 200 Hz */
	pca.prescale_logged = 0x1E;
	pca.sleep_logged = 1;
	pca.irq = avr_alloc_irq(&avr->irq_pool, 0, 2, names);
	avr_irq_register_notify(pca.irq + TWI_IRQ_OUTPUT, pca_hook, NULL);
	avr_connect_irq(pca.irq + TWI_IRQ_INPUT, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
	avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), pca.irq + TWI_IRQ_OUTPUT);
}

/* ---- resets ---- */

static void reset_with(const char *cause) {
	uint64_t before = now_cycles();
	avr_reset(avr);
	if (now_cycles() < before) cycle_base += before - now_cycles();
	avr_regbit_setto(avr, avr->reset_flags.porf, strcmp(cause, "power-on") == 0);
	avr_regbit_setto(avr, avr->reset_flags.extrf, strcmp(cause, "external") == 0);
	avr_regbit_setto(avr, avr->reset_flags.borf, strcmp(cause, "brown-out") == 0);
	avr_regbit_setto(avr, avr->reset_flags.wdrf, 0);
	/* avr_reset drops every cycle timer: the wire starts again */
	wire_busy = 0;
	if (rxq_len > 0) {
		wire_busy = 1;
		avr_cycle_timer_register(avr, BYTE_CYCLES, wire_tick, NULL);
	}
	rx_line_len = 0;
	tx_line_len = 0;
	fprintf(stderr, "boot %.0f %s\n", now_us(), cause);
}

static void on_sigusr1(int sig) {
	(void)sig;
	brownout_requested = 1;
}

static void on_sigusr2(int sig) {
	(void)sig;
	mark_requested = 1;
}

/* simavr's default sleep waits in real time; the pacing below does that instead */
static void no_sleep(avr_t *a, avr_cycle_count_t how_long) {
	(void)a;
	(void)how_long;
}

static uint64_t wall_ns(void) {
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000000ULL + (uint64_t)ts.tv_nsec;
}

/* Whether a client holds the pty's slave open (the master sees a hang-up when nobody does). */
static int client_present(void) {
	struct pollfd p = {.fd = master, .events = POLLIN};
	if (poll(&p, 1, 0) < 0) return connected;
	return !(p.revents & POLLHUP);
}

static void usage(void) {
	fprintf(stderr, "usage: visarm-harness [--no-pca] [--time-scale F] FIRMWARE.elf\n");
	exit(2);
}

int main(int argc, char **argv) {
	const char *elf = NULL;
	int with_pca = 1;
	double time_scale = 1.0; /* wall seconds per simulated second */
	for (int i = 1; i < argc; i++) {
		if (strcmp(argv[i], "--no-pca") == 0) with_pca = 0;
		else if (strcmp(argv[i], "--time-scale") == 0 && i + 1 < argc) time_scale = atof(argv[++i]);
		else if (argv[i][0] == '-') usage();
		else elf = argv[i];
	}
	if (!elf || !(time_scale > 0.0)) usage();

	/* simavr prints what it loads on stdout, where the pty's path must come first */
	int real_stdout = dup(1);
	dup2(2, 1);
	elf_firmware_t fw;
	memset(&fw, 0, sizeof fw);
	if (elf_read_firmware(elf, &fw) != 0) {
		fprintf(stderr, "visarm-harness: cannot read %s\n", elf);
		return 3;
	}
	avr = avr_make_mcu_by_name(MCU);
	if (!avr) {
		fprintf(stderr, "visarm-harness: simavr has no %s\n", MCU);
		return 3;
	}
	avr_init(avr);
	avr->frequency = F_CPU;
	avr->log = 1; /* errors only */
	avr_load_firmware(avr, &fw);
	avr->frequency = F_CPU;
	avr->sleep = no_sleep;
	fflush(stdout);
	dup2(real_stdout, 1);
	close(real_stdout);

	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
	flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
	uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_hook, NULL);
	if (with_pca) pca_attach();

	master = posix_openpt(O_RDWR | O_NOCTTY);
	if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
		perror("visarm-harness: pty");
		return 3;
	}
	fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
	/* open the slave once, raw (no echo, no line editing), and close it: from then on the
	 * master sees a hang-up until a client opens it */
	int slave = open(ptsname(master), O_RDWR | O_NOCTTY);
	if (slave < 0) {
		perror("visarm-harness: pty slave");
		return 3;
	}
	struct termios tio;
	if (tcgetattr(slave, &tio) == 0) {
		cfmakeraw(&tio);
		tcsetattr(slave, TCSANOW, &tio);
	}
	close(slave);
	printf("%s\n", ptsname(master));
	fflush(stdout);
	setvbuf(stderr, NULL, _IOLBF, 0);
	signal(SIGUSR1, on_sigusr1);
	signal(SIGUSR2, on_sigusr2);
	signal(SIGPIPE, SIG_IGN);

	reset_with("power-on");
	uint64_t wall0 = wall_ns();
	uint64_t cyc0 = now_cycles();
	const double cycles_per_ns = F_CPU / 1e9 / time_scale;
	for (;;) {
		int present = client_present();
		if (present && !connected) {
			connected = 1;
			/* whatever arrived before the open is not for this client */
			rxq_len = 0;
			txq_len = 0;
			fprintf(stderr, "open %.0f\n", now_us());
			reset_with("external");
		} else if (!present && connected) {
			connected = 0;
			txq_len = 0;
			fprintf(stderr, "close %.0f\n", now_us());
		}
		if (mark_requested) {
			mark_requested = 0;
			fprintf(stderr, "mark %.0f\n", now_us());
		}
		if (brownout_requested) {
			brownout_requested = 0;
			reset_with("brown-out");
		}
		if (connected) {
			uint8_t buf[512];
			ssize_t n;
			while ((n = read(master, buf, sizeof buf)) > 0) queue_rx(buf, (size_t)n);
		}

		uint64_t wall = wall_ns();
		uint64_t target = cyc0 + (uint64_t)((double)(wall - wall0) * cycles_per_ns);
		uint64_t lag_cycles = (uint64_t)LAG_MS * (F_CPU / 1000);
		if (target > now_cycles() + lag_cycles) {
			/* fell behind (the machine is busy): drop the lag, never race to catch up */
			double dropped_ms = (double)(target - now_cycles()) * 1000.0 / F_CPU;
			fprintf(stderr, "lag %.0f %.1f\n", now_us(), dropped_ms);
			cyc0 = now_cycles();
			wall0 = wall;
			target = cyc0;
		}
		while (now_cycles() < target) {
			int state = avr_run(avr);
			if (state == cpu_Done || state == cpu_Crashed) {
				fprintf(stderr, "crash %.0f state %d\n", now_us(), state);
				reset_with("power-on");
				break;
			}
		}
		flush_tx();
		/* level with the wall clock: let it run ahead by a slice (or until host bytes come),
		 * then follow it; the AVR never runs ahead of it */
		if (connected) {
			struct pollfd p = {.fd = master, .events = POLLIN};
			poll(&p, 1, SLICE_US / 1000);
		} else {
			struct timespec ts = {0, SLICE_US * 1000L};
			nanosleep(&ts, NULL);
		}
	}
}
