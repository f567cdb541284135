# `make install` and `make uninstall`: the library with its headers and pkg-config file, the
# tools with their helper scripts, the default configs, the Falcon's udev rule, and the pcnld
# systemd unit with its sysusers.d entry.  Included by the Makefile after the build lists.
#
# Directories (GNU-style names; each can be set on the command line, all must be absolute):
#   PREFIX       /usr/local
#   BINDIR       $(PREFIX)/bin
#   LIBDIR       $(PREFIX)/lib                  libpcnl.a, pkgconfig/pcnl.pc
#   INCLUDEDIR   $(PREFIX)/include              headers under pcnl/src, pcnl/hal, pcnl/fsm
#   DATADIR      BINDIR/../share (derived)      the tools' helper scripts under pcnl/<tool>/;
#                                               the tools look for them there, relative to
#                                               their own executable, so it is not settable
#   SYSCONFDIR   /etc                           configs under pcnl/: /etc/pcnl is where the tools
#                                               look (after $PCNL_CONFIG_DIR), whatever PREFIX;
#                                               for another SYSCONFDIR set PCNL_CONFIG_DIR
#   UNITDIR      $(PREFIX)/lib/systemd/system   pcnld.service
#   UDEVDIR      $(PREFIX)/lib/udev/rules.d     the Falcon's rule
#   SYSUSERSDIR  $(PREFIX)/lib/sysusers.d       pcnl.conf (the daemon's user)
# systemd and udev read /usr/lib/... and /usr/local/lib/...; for another PREFIX point UNITDIR,
# UDEVDIR and SYSUSERSDIR at /etc/systemd/system, /etc/udev/rules.d and /etc/sysusers.d.
# DESTDIR (empty, or an absolute path) is prepended to every destination for staged installs;
# no installed file mentions it.
#
# Where pcnld writes at run time is systemd's, not a variable: the unit's RuntimeDirectory,
# LogsDirectory and StateDirectory (pcnl) are /run/pcnl (the control socket), /var/log/pcnl (the
# logs) and /var/lib/pcnl, made for user pcnl at each start. The installed configs say so: a
# relative [control] socket or [log] dir (the repository's ../out) is rewritten to them.
#
# Configs are conffiles: an existing one that differs from the shipped file (edited on site:
# calibration, safety limits) is kept and the shipped one is written beside it as NAME.new;
# uninstall removes a config only when it is still the shipped file (tools/install/conffile.sh).

PREFIX     ?= /usr/local
BINDIR     ?= $(PREFIX)/bin
LIBDIR     ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
SYSCONFDIR ?= /etc
UNITDIR     ?= $(PREFIX)/lib/systemd/system
UDEVDIR     ?= $(PREFIX)/lib/udev/rules.d
SYSUSERSDIR ?= $(PREFIX)/lib/sysusers.d
DESTDIR     ?=
DATADIR     := $(patsubst %/,%,$(dir $(BINDIR)))/share
RUN_DIR     := /run/pcnl
LOG_DIR     := /var/log/pcnl

INSTALL_DIRS := PREFIX BINDIR LIBDIR INCLUDEDIR SYSCONFDIR UNITDIR UDEVDIR SYSUSERSDIR

# check_dir NAME: a make error unless $(NAME) is one absolute path, not /, without a trailing
# slash or characters the recipes would have to quote.
check_dir = $(strip \
  $(if $(filter-out 1,$(words $($(1)))),$(error $(1)='$($(1))' must be one absolute path without spaces)) \
  $(if $(filter /%,$($(1))),,$(error $(1)=$($(1)) is not an absolute path (it must start with /))) \
  $(if $(filter / %/,$($(1))),$(error $(1)=$($(1)): no trailing slash (and not / itself))) \
  $(foreach c,' " $$ \ | & ; * ? #,$(if $(findstring $(c),$($(1))),$(error $(1)=$($(1)) contains '$(c)'))))

ifneq ($(filter install uninstall,$(MAKECMDGOALS)),)
  $(foreach v,$(INSTALL_DIRS),$(call check_dir,$(v)))
  ifneq ($(DESTDIR),)
    $(call check_dir,DESTDIR)
  endif
endif

# ---------------------------------------------------------------------------- what is installed
INSTALL_HEADERS := $(shell find src hal fsm -name '*.hpp' 2>/dev/null | sort)
# Everything in a tool's directory that is neither source nor a README picture: its scripts.
INSTALL_DATA    := $(sort $(filter-out %.cpp %.hpp %.png,$(wildcard $(TOOL_NAMES:%=tools/%/*))))
INSTALL_CONFIGS := $(sort $(wildcard config/*.toml config/scenarios/*.toml))
INSTALL_UDEV    := $(sort $(wildcard config/udev/*.rules))

# Destinations, without DESTDIR.
DEST_LIB      := $(LIBDIR)/libpcnl.a
DEST_PC       := $(LIBDIR)/pkgconfig/pcnl.pc
DEST_HEADERS  := $(INSTALL_HEADERS:%=$(INCLUDEDIR)/pcnl/%)
DEST_TOOLS    := $(TOOL_NAMES:%=$(BINDIR)/%)
DEST_DATA     := $(INSTALL_DATA:tools/%=$(DATADIR)/pcnl/%)
DEST_UDEV     := $(INSTALL_UDEV:config/udev/%=$(UDEVDIR)/%)
DEST_UNIT     := $(UNITDIR)/pcnld.service
DEST_SYSUSERS := $(SYSUSERSDIR)/pcnl.conf
conf_dest      = $(1:config/%=$(SYSCONFDIR)/pcnl/%)

# libdir and includedir say ${prefix} when they lie under it, so the file stays relocatable.
under_prefix = $(patsubst $(PREFIX)/%,$${prefix}/%,$(1))
SUBST = sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@LIBDIR@|$(call under_prefix,$(LIBDIR))|g' \
  -e 's|@INCLUDEDIR@|$(call under_prefix,$(INCLUDEDIR))|g' -e 's|@BINDIR@|$(BINDIR)|g' \
  -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' -e 's|@VERSION@|$(PCNL_VERSION)|g' -e 's|@LDOPT@|$(if $(LDOPT_$(CONF)), $(strip $(LDOPT_$(CONF))))|g'

define newline


endef
# put MODE,SRC,DEST: one recipe line installing SRC as DESTDIR/DEST.
put = install -D -m $(1) $(2) $(DESTDIR)$(3)$(newline)
# gen SRC,DEST: one recipe line writing SRC with the placeholders substituted to DESTDIR/DEST.
gen = install -d $(DESTDIR)$(dir $(2)) && $(SUBST) $(1) > $(DESTDIR)$(2) && chmod 644 $(DESTDIR)$(2)$(newline)
# conf ACTION,SRC: one recipe line for the conffile SRC.
conf = sh tools/install/conffile.sh $(1) $(2) $(DESTDIR)$(call conf_dest,$(2)) $(RUN_DIR) $(LOG_DIR)$(newline)

.PHONY: install uninstall

# The library and tools of $(CONF) (release by default) are built first, as the invoking user:
# run `make` before `sudo make install`, or the build tree gets root-owned files.
install: $(LIB) $(TOOL_BINS)
	$(call put,644,$(LIB),$(DEST_LIB))
	$(call gen,tools/install/pcnl.pc.in,$(DEST_PC))
	$(foreach h,$(INSTALL_HEADERS),$(call put,644,$(h),$(INCLUDEDIR)/pcnl/$(h)))
	$(foreach t,$(TOOL_NAMES),$(call put,755,$(BUILD)/bin/$(t),$(BINDIR)/$(t)))
	$(foreach f,$(INSTALL_DATA),$(call put,644,$(f),$(f:tools/%=$(DATADIR)/pcnl/%)))
	$(foreach f,$(INSTALL_CONFIGS),$(call conf,install,$(f)))
	$(foreach f,$(INSTALL_UDEV),$(call put,644,$(f),$(f:config/udev/%=$(UDEVDIR)/%)))
	$(call gen,tools/install/pcnld.service,$(DEST_UNIT))
	$(call put,644,tools/install/pcnl.sysusers,$(DEST_SYSUSERS))
	@echo "installed pcnl $(PCNL_VERSION) ($(CONF)) under $(DESTDIR)$(PREFIX); on the target:"
	@echo "  systemd-sysusers && systemctl daemon-reload && udevadm control --reload   (then replug the Falcon)"

# Removes what install put there (the lists above, from this source tree), then the directories
# that are pcnl's alone if they are empty; never a shared directory such as BINDIR.
uninstall:
	rm -f $(addprefix $(DESTDIR),$(DEST_LIB) $(DEST_PC) $(DEST_HEADERS) $(DEST_TOOLS) $(DEST_DATA) \
	  $(DEST_UDEV) $(DEST_UNIT) $(DEST_SYSUSERS))
	$(foreach f,$(INSTALL_CONFIGS),$(call conf,uninstall,$(f)))
	@for d in $(DESTDIR)$(INCLUDEDIR)/pcnl $(DESTDIR)$(DATADIR)/pcnl $(DESTDIR)$(SYSCONFDIR)/pcnl; do \
	  [ ! -d $$d ] || find $$d -depth -type d -empty -delete; \
	done
