ferroclimb_add_part(drivers PUBLIC_DEPS ferroclimb::core Threads::Threads)
