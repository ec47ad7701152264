# arduino-mk settings for this sketch (Debian's arduino-core-avr and
# arduino-mk). firmware/Makefile runs it with OBJDIR and EXTRA_CPPFLAGS for
# the board and the simavr builds; arduino-mk wants this file here, in the
# sketch folder, for its own sub-makes (upload runs "make reset").
ARDUINO_DIR   ?= /usr/share/arduino
ARDMK_DIR     ?= /usr/share/arduino
AVR_TOOLS_DIR ?= /usr
BOARD_TAG     ?= uno
TARGET        ?= msslam_fw
MONITOR_PORT  ?= $(PORT)
# Debian keeps avrdude.conf in /etc, not under AVR_TOOLS_DIR
AVRDUDE_CONF  ?= /etc/avrdude.conf
# Debian 12's avr-libc lacks DECIMAL_DIG, which arduino-core-avr's headers use.
CPPFLAGS      += -DDECIMAL_DIG=__DECIMAL_DIG__ -Wall -Wextra -DSERIAL_TX_BUFFER_SIZE=32 $(EXTRA_CPPFLAGS)
include $(ARDMK_DIR)/Arduino.mk
