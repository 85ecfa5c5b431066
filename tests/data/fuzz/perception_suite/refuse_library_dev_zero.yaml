library: /dev/zero
