# arduino-mk settings for the sketch in msslam_fw/ (run from that folder;
# firmware/Makefile does). Debian's arduino-core-avr and arduino-mk.
ARDUINO_DIR   ?= /usr/share/arduino
ARDMK_DIR     ?= /usr/share/arduino
AVR_TOOLS_DIR ?= /usr
BOARD_TAG     ?= uno
TARGET        ?= msslam_fw
MONITOR_PORT  ?= $(PORT)
# Debian 12's avr-libc lacks DECIMAL_DIG, which arduino-core-avr's headers use.
CPPFLAGS      += -DDECIMAL_DIG=__DECIMAL_DIG__ -Wall -Wextra -DSERIAL_TX_BUFFER_SIZE=32 $(EXTRA_CPPFLAGS)
include $(ARDMK_DIR)/Arduino.mk
