#include "daemon/mqtt/mqtt_options.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

namespace uwb {
namespace {

Status Parse(const std::string& toml, MqttOptions* o) {
  Settings s;
  if (Status st = ApplyToml(toml, "t.toml", &s); !st.ok()) return st;
  return MqttOptionsFromSettings(s, "9.9", o);
}

TEST(MqttOptions, DefaultsFromTheSiteId) {
  MqttOptions o;
  ASSERT_TRUE(Parse("site_id = \"hall-2\"\nmqtt_url = \"mqtt://broker.lan\"\n", &o).ok());
  EXPECT_EQ(o.host, "broker.lan");
  EXPECT_EQ(o.port, 1883);
  EXPECT_FALSE(o.tls);
  EXPECT_EQ(o.prefix, "uwb/hall-2");
  EXPECT_EQ(o.client_id, "uwbd-hall-2");
  EXPECT_EQ(o.layout, MqttTopicLayout::kNative);
  ASSERT_TRUE(Parse("mqtt_url = \"mqtts://[::1]:9000\"\nmqtt_topic_layout = \"pans\"\nmqtt_qos = 1\n", &o).ok());
  EXPECT_EQ(o.host, "::1");
  EXPECT_EQ(o.port, 9000);
  EXPECT_TRUE(o.tls);
  EXPECT_EQ(o.qos, 1);
  EXPECT_EQ(o.layout, MqttTopicLayout::kPans);
  ASSERT_TRUE(Parse("mqtt_url = \"mqtts://b\"\n", &o).ok());
  EXPECT_EQ(o.port, 8883);
  EXPECT_FALSE(MqttEnabled(Settings{}));
}

TEST(MqttOptions, BadValuesNameTheSetting) {
  MqttOptions o;
  Status st = Parse("mqtt_url = \"http://b\"\n", &o);
  EXPECT_NE(std::string(st.message()).find("mqtt_url"), std::string::npos) << st.message();
  st = Parse("mqtt_url = \"mqtt://b:0\"\n", &o);
  EXPECT_NE(std::string(st.message()).find("bad port"), std::string::npos) << st.message();
  st = Parse("mqtt_url = \"mqtt://user:pw@b\"\n", &o);
  EXPECT_NE(std::string(st.message()).find("mqtt_password_file"), std::string::npos) << st.message();
  st = Parse("mqtt_url = \"mqtt://b\"\nmqtt_ca_file = \"/x\"\n", &o);
  EXPECT_NE(std::string(st.message()).find("not mqtts://"), std::string::npos) << st.message();
  st = Parse("mqtt_topic_layout = \"pozyx\"\n", &o);
  EXPECT_NE(std::string(st.message()).find("mqtt_topic_layout"), std::string::npos) << st.message();
  st = Parse("mqtt_topic_prefix = \"uwb/#\"\n", &o);
  EXPECT_NE(std::string(st.message()).find("wildcards"), std::string::npos) << st.message();
  st = Parse("site_id = \"a/b\"\n", &o);
  EXPECT_NE(std::string(st.message()).find("site_id"), std::string::npos) << st.message();
  st = Parse("mqtt_url = \"mqtt://b\"\nmqtt_username = \"u\"\nmqtt_password_file = \"/nonexistent/pw\"\n", &o);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(st.message()).find("/nonexistent/pw"), std::string::npos) << st.message();
}

TEST(MqttOptions, PasswordIsTheFirstLineOfTheFile) {
  char path[] = "/tmp/uwb_mqtt_pw_XXXXXX";
  const int fd = ::mkstemp(path);
  ASSERT_GE(fd, 0);
  ::close(fd);
  std::ofstream(path) << "s3cret\nignored\n";
  MqttOptions o;
  ASSERT_TRUE(Parse(std::string("mqtt_url = \"mqtt://b\"\nmqtt_username = \"u\"\nmqtt_password_file = \"") + path +
                        "\"\n",
                    &o)
                  .ok());
  EXPECT_EQ(o.username, "u");
  EXPECT_EQ(o.password, "s3cret");
  ::unlink(path);
}

}  // namespace
}  // namespace uwb
