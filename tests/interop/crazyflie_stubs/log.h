#pragma once
#define LOG_GROUP_START(name)
#define LOG_GROUP_STOP(name)
#define LOG_ADD(type, name, address)
#define LOG_FLOAT 7
